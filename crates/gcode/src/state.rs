//! Machine state (modes and position) and layer tracking.

use crate::{Token, TokenKind, TokenSink};

/// Kind of a motion command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MotionKind {
    /// `G0`
    Rapid,
    /// `G1`
    Linear,
    /// `G2` (clockwise arc)
    ArcCw,
    /// `G3` (counter-clockwise arc)
    ArcCcw,
}

/// Arc parameters of a `G2`/`G3` move, in mm.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArcParams {
    /// `I`: X offset of the centre from the start point (0 if absent).
    pub i: f64,
    /// `J`: Y offset of the centre from the start point (0 if absent).
    pub j: f64,
    /// `R`: radius form, if given.
    pub r: Option<f64>,
}

/// One move, in mm, in the file's (logical) coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// G0/G1/G2/G3.
    pub kind: MotionKind,
    /// Position before the move: X Y Z E.
    pub from: [f64; 4],
    /// Position after the move: X Y Z E.
    pub to: [f64; 4],
    /// E increased.
    pub extrudes: bool,
    /// E decreased (retraction).
    pub retract: bool,
    /// Feed rate in effect for this move, mm/min (modal: the last `F` seen,
    /// including one on this line); `None` if no `F` was ever given.
    pub feed: Option<f64>,
    /// Arc parameters for `G2`/`G3`.
    pub arc: Option<ArcParams>,
}

impl Motion {
    /// True if X or Y changes.
    #[inline]
    pub fn moves_xy(&self) -> bool {
        self.from[0] != self.to[0] || self.from[1] != self.to[1]
    }
}

/// Tracked modes and position.
///
/// Semantics (Marlin 2 by default):
/// - `G90`/`G91` set absolute/relative for X, Y, Z **and E**; `M82`/`M83`
///   then set E alone, so `G90` followed by `M83` gives relative E. Set
///   [`MachineState::g90_sets_e`] to false for Klipper/RepRapFirmware/Marlin 1
///   semantics (there E is relative if `G91` **or** `M83`).
/// - `G92 X.. E..` sets the given axes (always absolute, in current units);
///   `G92` without axes sets all four to 0 (RepRap wiki, Klipper; Marlin
///   ignores it).
/// - `G20`/`G21`: inch/mm; positions and feeds are kept in mm.
/// - `G28` homes the named axes (`G28 X`, `G28 X0`) or X, Y and Z, to 0;
///   it is not reported as a [`Motion`].
/// - Modal motion: a line with axis words and no G/M/T command (CNC style
///   `X10 Y20`) moves with the last G0..G3.
#[derive(Debug, Clone, PartialEq)]
pub struct MachineState {
    pos: [f64; 4],
    relative_xyz: bool,
    relative_e: bool,
    /// Marlin 2 `G90`/`G91` also set the E mode (default true).
    pub g90_sets_e: bool,
    inches: bool,
    feed: Option<f64>,
    motion_mode: Option<MotionKind>,
    tool: Option<i64>,
}

impl Default for MachineState {
    fn default() -> Self {
        Self::new()
    }
}

const INCH: f64 = 25.4;

impl MachineState {
    /// Power-on state: position 0, absolute, mm, no feed, no motion mode.
    pub fn new() -> Self {
        MachineState {
            pos: [0.0; 4],
            relative_xyz: false,
            relative_e: false,
            g90_sets_e: true,
            inches: false,
            feed: None,
            motion_mode: None,
            tool: None,
        }
    }

    /// Current X Y Z E in mm.
    #[inline]
    pub fn position(&self) -> [f64; 4] {
        self.pos
    }

    /// `G91` in effect for X Y Z.
    pub fn relative_xyz(&self) -> bool {
        self.relative_xyz
    }

    /// E moves are relative (`M83`, or `G91` as the mode rules say).
    pub fn relative_e(&self) -> bool {
        self.relative_e || (!self.g90_sets_e && self.relative_xyz)
    }

    /// `G20` in effect.
    pub fn inches(&self) -> bool {
        self.inches
    }

    /// Last feed rate in mm/min.
    pub fn feed(&self) -> Option<f64> {
        self.feed
    }

    /// Last selected tool (`T0`, `T1`, ...).
    pub fn tool(&self) -> Option<i64> {
        self.tool
    }

    /// Current modal motion (last G0..G3).
    pub fn motion_mode(&self) -> Option<MotionKind> {
        self.motion_mode
    }

    /// Apply one tokenized line (`tokens` from [`crate::Parser::parse`] of
    /// `text`); returns the move it makes, if any. Lines with a motion
    /// command but no axis word (`G1 F1800`) update the feed and return `None`.
    pub fn apply(&mut self, text: &[u8], tokens: &[Token]) -> Option<Motion> {
        let _ = text;
        let mut line = self.line();
        for &t in tokens {
            line.token(t);
        }
        line.finish()
    }

    /// Applies one line token by token, as [`crate::tokenize_into`] hands
    /// them over: feed every token of the line to the returned
    /// [`LineApply`], then [`LineApply::finish`] gives what
    /// [`MachineState::apply`] gives, without a token list.
    pub fn line(&mut self) -> LineApply<'_> {
        LineApply {
            state: self,
            motion: None,
            other_cmd: false,
            g28: false,
            g92: false,
            axes: [None; 4],
            home: [false; 3],
            f: None,
            ai: None,
            aj: None,
            ar: None,
        }
    }
}

/// A layer reported by [`HeightTracker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layer {
    /// 0-based layer index (in order of appearance).
    pub index: usize,
    /// Z height of the layer, mm.
    pub z: f64,
}

/// One line being applied to a [`MachineState`] (see [`MachineState::line`]).
#[derive(Debug)]
pub struct LineApply<'s> {
    state: &'s mut MachineState,
    motion: Option<MotionKind>,
    other_cmd: bool,
    g28: bool,
    g92: bool,
    axes: [Option<f64>; 4],
    home: [bool; 3],
    f: Option<f64>,
    ai: Option<f64>,
    aj: Option<f64>,
    ar: Option<f64>,
}

impl TokenSink for LineApply<'_> {
    #[inline]
    fn token(&mut self, t: Token) {
        match t.kind {
            TokenKind::Word => {
                let Some(n) = t.number else { return };
                match t.upper() {
                    b'G' => match n.scaled(1) {
                        Some(0) => self.motion = Some(MotionKind::Rapid),
                        Some(10) => self.motion = Some(MotionKind::Linear),
                        Some(20) => self.motion = Some(MotionKind::ArcCw),
                        Some(30) => self.motion = Some(MotionKind::ArcCcw),
                        Some(200) => self.state.inches = true,
                        Some(210) => self.state.inches = false,
                        Some(900) => {
                            self.state.relative_xyz = false;
                            if self.state.g90_sets_e {
                                self.state.relative_e = false;
                            }
                        }
                        Some(910) => {
                            self.state.relative_xyz = true;
                            if self.state.g90_sets_e {
                                self.state.relative_e = true;
                            }
                        }
                        Some(280) => self.g28 = true,
                        Some(920) => self.g92 = true,
                        _ => self.other_cmd = true,
                    },
                    b'M' => match n.as_int() {
                        Some(82) => self.state.relative_e = false,
                        Some(83) => self.state.relative_e = true,
                        _ => self.other_cmd = true,
                    },
                    b'T' => {
                        self.other_cmd = true;
                        if let Some(v) = n.as_int() {
                            self.state.tool = Some(v);
                        }
                    }
                    b'X' => self.axes[0] = Some(n.value()),
                    b'Y' => self.axes[1] = Some(n.value()),
                    b'Z' => self.axes[2] = Some(n.value()),
                    b'E' => self.axes[3] = Some(n.value()),
                    b'F' => self.f = Some(n.value()),
                    b'I' => self.ai = Some(n.value()),
                    b'J' => self.aj = Some(n.value()),
                    b'R' => self.ar = Some(n.value()),
                    _ => {}
                }
            }
            TokenKind::Letter => match t.upper() {
                b'X' => self.home[0] = true,
                b'Y' => self.home[1] = true,
                b'Z' => self.home[2] = true,
                _ => {}
            },
            _ => {}
        }
    }
}

impl LineApply<'_> {
    /// The move the line makes, if any (the state is updated).
    pub fn finish(self) -> Option<Motion> {
        let st = self.state;
        let mut home = self.home;
        let unit = if st.inches { INCH } else { 1.0 };
        if self.g92 {
            if self.axes.iter().all(Option::is_none) {
                st.pos = [0.0; 4];
            } else {
                for (p, a) in st.pos.iter_mut().zip(self.axes) {
                    if let Some(v) = a {
                        *p = v * unit;
                    }
                }
            }
            return None;
        }
        if self.g28 {
            for (k, h) in home.iter_mut().enumerate() {
                *h |= self.axes[k].is_some();
            }
            if !home.iter().any(|&h| h) {
                home = [true; 3];
            }
            for (p, h) in st.pos.iter_mut().zip(home) {
                if h {
                    *p = 0.0;
                }
            }
            return None;
        }
        let kind = match self.motion {
            Some(k) => {
                st.motion_mode = Some(k);
                k
            }
            None if !self.other_cmd => st.motion_mode?,
            None => return None,
        };
        if let Some(f) = self.f {
            st.feed = Some(f * unit);
        }
        let is_arc = matches!(kind, MotionKind::ArcCw | MotionKind::ArcCcw);
        let arc_words = self.ai.is_some() || self.aj.is_some() || self.ar.is_some();
        if self.axes.iter().all(Option::is_none) && !(is_arc && arc_words) {
            return None;
        }
        let from = st.pos;
        let rel_e = st.relative_e();
        for (k, a) in self.axes.iter().enumerate() {
            if let Some(v) = a {
                let rel = if k == 3 { rel_e } else { st.relative_xyz };
                let v = v * unit;
                st.pos[k] = if rel { st.pos[k] + v } else { v };
            }
        }
        let to = st.pos;
        Some(Motion {
            kind,
            from,
            to,
            extrudes: to[3] > from[3],
            retract: to[3] < from[3],
            feed: st.feed,
            arc: is_arc.then(|| ArcParams {
                i: self.ai.unwrap_or(0.0) * unit,
                j: self.aj.unwrap_or(0.0) * unit,
                r: self.ar.map(|r| r * unit),
            }),
        })
    }
}

/// Detects layer changes from a stream of [`Motion`]s: a new layer starts
/// when an **extruding move in X/Y** happens at a Z different from the
/// current layer's Z. Travel moves (z-hops) and extrude-only moves
/// (unretracts at a hopped Z) never start a layer.
///
/// This reports the heights at which a file prints (geometry, as the paths
/// converter needs it), one event per extruding move at a new height. The
/// layer *numbering* every gcz tool shares (`.gcz` index, `gcz cat`/`gcz
/// send --from-layer`, `gcz info`) is [`crate::layers`]: it starts layers
/// at lines a resuming printer can start from, with layer 0 for the start
/// G-code.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightTracker {
    current: Option<Layer>,
    /// Z difference (mm) below which two heights are the same layer (default 1e-6).
    pub tolerance: f64,
}

impl Default for HeightTracker {
    fn default() -> Self {
        Self::new()
    }
}

impl HeightTracker {
    /// No layer yet.
    pub fn new() -> Self {
        HeightTracker {
            current: None,
            tolerance: 1e-6,
        }
    }

    /// The current layer, if any extrusion happened yet.
    pub fn current(&self) -> Option<Layer> {
        self.current
    }

    /// Feed one move; returns the new layer if this move starts one.
    pub fn feed(&mut self, m: &Motion) -> Option<Layer> {
        if !m.extrudes || !m.moves_xy() {
            return None;
        }
        let z = m.to[2];
        match self.current {
            Some(c) if (c.z - z).abs() <= self.tolerance => None,
            c => {
                let l = Layer {
                    index: c.map_or(0, |c| c.index + 1),
                    z,
                };
                self.current = Some(l);
                Some(l)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Parser;

    fn run(src: &str) -> (MachineState, Vec<Option<Motion>>) {
        let mut st = MachineState::new();
        let mut p = Parser::new();
        let mut v = Vec::new();
        for line in src.lines() {
            let t = p.parse(line.as_bytes());
            v.push(st.apply(line.as_bytes(), t));
        }
        (st, v)
    }

    fn close(a: [f64; 4], b: [f64; 4]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
    }

    #[test]
    fn absolute_moves() {
        let (st, v) = run("G1 X10 Y20 E1 F1800\nG0 X5\nG1 Y1 E0.5");
        let m = v[0].unwrap();
        assert_eq!(m.kind, MotionKind::Linear);
        assert_eq!((m.from, m.to), ([0.0; 4], [10.0, 20.0, 0.0, 1.0]));
        assert!(m.extrudes && !m.retract);
        assert_eq!(m.feed, Some(1800.0));
        let m = v[1].unwrap();
        assert_eq!(
            (m.kind, m.to, m.extrudes, m.feed),
            (
                MotionKind::Rapid,
                [5.0, 20.0, 0.0, 1.0],
                false,
                Some(1800.0)
            )
        );
        assert!(v[2].unwrap().retract);
        assert_eq!(st.position(), [5.0, 1.0, 0.0, 0.5]);
    }

    #[test]
    fn g91_relative() {
        let (st, v) = run("G1 X10 Y10 Z1\nG91\nG1 X1 Y-2 Z0.2 E3\nG1 X1 E1\nG90\nG1 X0");
        assert_eq!(v[2].unwrap().to, [11.0, 8.0, 1.2, 3.0]);
        assert!(close(v[3].unwrap().to, [12.0, 8.0, 1.2, 4.0]));
        // G90 (Marlin) makes E absolute again
        assert!(!st.relative_e() && !st.relative_xyz());
        assert!(close(st.position(), [0.0, 8.0, 1.2, 4.0]));
    }

    #[test]
    fn m83_relative_e() {
        let (st, v) = run("G90\nM83\nG1 X1 E0.5\nG1 X2 E0.5\nG1 E-1\nM82\nG1 E5");
        assert_eq!(v[2].unwrap().to[3], 0.5);
        assert_eq!(v[3].unwrap().to[3], 1.0);
        assert!(v[3].unwrap().extrudes);
        let r = v[4].unwrap();
        assert!(r.retract && !r.extrudes && !r.moves_xy());
        assert_eq!(r.to[3], 0.0);
        assert_eq!(st.position()[3], 5.0);
        // M83 then G90: Marlin 2 makes E absolute, Klipper keeps it relative
        let (st, _) = run("M83\nG90");
        assert!(!st.relative_e());
        let mut st = MachineState::new();
        st.g90_sets_e = false;
        let mut p = Parser::new();
        for l in ["M83", "G90"] {
            st.apply(l.as_bytes(), p.parse(l.as_bytes()));
        }
        assert!(st.relative_e());
    }

    #[test]
    fn g92() {
        let (st, v) = run("G1 X5 E10\nG92 E0\nG1 X6 E0.4\nG92 X1 Y2\nG92");
        assert!(v[1].is_none());
        let m = v[2].unwrap();
        assert_eq!((m.from[3], m.to[3], m.extrudes), (0.0, 0.4, true));
        assert!(v[3].is_none());
        assert_eq!(st.position(), [0.0; 4]);
        let (st, _) = run("G1 X5 Y6 E10\nG92 X1 Y2");
        assert_eq!(st.position(), [1.0, 2.0, 0.0, 10.0]);
    }

    #[test]
    fn g20_inches() {
        let (st, v) = run("G20\nG1 X1 Y0.5 F10\nG91\nG1 X1\nG21\nG1 X1");
        let m = v[1].unwrap();
        assert_eq!(m.to, [25.4, 12.7, 0.0, 0.0]);
        assert_eq!(m.feed, Some(254.0));
        assert!(close(v[3].unwrap().to, [50.8, 12.7, 0.0, 0.0]));
        assert!(close(st.position(), [51.8, 12.7, 0.0, 0.0]));
        assert!(!st.inches());
    }

    #[test]
    fn g28_home_and_modal() {
        let (st, v) = run("G1 X5 Y6 Z7\nG28 X\nG28 Y0\nG1 X9 Y9 Z9\nG28\nG0 X3\nY4\nM104 S200\nT1");
        assert!(v[1].is_none());
        assert_eq!(v[5].unwrap().to[..3], [3.0, 0.0, 0.0]);
        let m = v[6].unwrap();
        assert_eq!((m.kind, m.to[1]), (MotionKind::Rapid, 4.0));
        assert!(v[7].is_none() && v[8].is_none());
        assert_eq!(st.position(), [3.0, 4.0, 0.0, 0.0]);
        assert_eq!(st.tool(), Some(1));
        let (st, _) = run("G1 X5 Y6 Z7\nG28 X\nG28 Y0");
        assert_eq!(st.position(), [0.0, 0.0, 7.0, 0.0]);
        let (st, _) = run("G1 X5 Y6 Z7\nG28 XY");
        assert_eq!(st.position(), [0.0, 0.0, 7.0, 0.0]);
    }

    #[test]
    fn arcs_and_feed_only() {
        let (_, v) = run("G1 F1200\nG2 X10 Y0 I5 J0 E1\nG3 I-5 J0\nG01 X1");
        assert!(v[0].is_none());
        let m = v[1].unwrap();
        assert_eq!(
            (m.kind, m.arc.unwrap().i, m.feed),
            (MotionKind::ArcCw, 5.0, Some(1200.0))
        );
        let m = v[2].unwrap();
        assert_eq!(m.kind, MotionKind::ArcCcw);
        assert_eq!(m.from, m.to);
        assert_eq!(v[3].unwrap().kind, MotionKind::Linear);
    }

    #[test]
    fn klipper_e_mode_and_inch_g92() {
        let mut st = MachineState::new();
        st.g90_sets_e = false;
        let mut p = Parser::new();
        let mut last = None;
        for l in [
            "G1 X1 E1",
            "G91",
            "G1 X1 E1",
            "G90",
            "G1 X5 E5",
            "G20",
            "G92 X1 E1",
        ] {
            last = st.apply(l.as_bytes(), p.parse(l.as_bytes())).or(last);
        }
        // under G91 E was relative (2), after G90 absolute again (5)
        assert_eq!(last.unwrap().to, [5.0, 0.0, 0.0, 5.0]);
        assert_eq!(st.position(), [25.4, 0.0, 0.0, 25.4]);
    }

    proptest::proptest! {
        /// The same path written in absolute and in relative coordinates ends
        /// in the same positions after every move.
        #[test]
        fn relative_equals_absolute(moves in proptest::collection::vec((-500i64..500, -500i64..500, 0i64..50, -20i64..100), 1..30),
                                    inches in proptest::bool::ANY) {
            let unit = if inches { 25.4 } else { 1.0 };
            let head = if inches { "G20\n" } else { "" };
            let (mut abs, mut rel) = (format!("{head}G90\nM82\n"), format!("{head}G91\n"));
            let mut cur = [0i64; 4];
            for (k, m) in moves.iter().enumerate() {
                let next = [m.0, m.1, m.2, m.3];
                abs.push_str(&format!("G1 X{} Y{} Z{} E{}\n", f(next[0]), f(next[1]), f(next[2]), f(next[3])));
                let d: Vec<i64> = (0..4).map(|i| next[i] - cur[i]).collect();
                if k % 2 == 0 {
                    rel.push_str(&format!("G1 X{} Y{} Z{} E{}\n", f(d[0]), f(d[1]), f(d[2]), f(d[3])));
                } else {
                    // no-space lower-case spelling, words in another order
                    rel.push_str(&format!("g1e{}z{}y{}x{}\n", f(d[3]), f(d[2]), f(d[1]), f(d[0])));
                }
                cur = next;
            }
            let (sa, va) = run(&abs);
            let (sr, vr) = run(&rel);
            let ma: Vec<Motion> = va.into_iter().flatten().collect();
            let mr: Vec<Motion> = vr.into_iter().flatten().collect();
            proptest::prop_assert_eq!(ma.len(), moves.len());
            proptest::prop_assert_eq!(mr.len(), moves.len());
            for ((a, r), m) in ma.iter().zip(&mr).zip(&moves) {
                proptest::prop_assert!(close(a.to, r.to), "{:?} vs {:?}", a.to, r.to);
                let want = [m.0, m.1, m.2, m.3].map(|v| v as f64 / 100.0 * unit);
                proptest::prop_assert!(close(a.to, want));
                proptest::prop_assert_eq!(a.extrudes, r.extrudes);
                proptest::prop_assert_eq!(a.retract, r.retract);
            }
            proptest::prop_assert!(close(sa.position(), sr.position()));
        }
    }

    /// Hundredths as G-code text: 123 -> "1.23", -5 -> "-0.05".
    fn f(v: i64) -> String {
        crate::Number::from_scaled(v, 2).to_string()
    }

    #[test]
    fn layers_ignore_z_hop() {
        let src = "G1 Z0.2\nG1 X1 Y1 E1\nG1 X2 E2\nG1 E1.5\nG1 Z0.6\nG0 X5 Y5\nG1 E2\nG1 Z0.2\nG1 X6 E3\n\
                   G1 Z0.4\nG1 X7 E4\nG1 Z0.8\nG1 X8\nG1 Z0.4\nG1 X9 E5";
        let (_, v) = run(src);
        let mut lt = HeightTracker::new();
        let layers: Vec<Layer> = v.iter().flatten().filter_map(|m| lt.feed(m)).collect();
        assert_eq!(
            layers,
            vec![Layer { index: 0, z: 0.2 }, Layer { index: 1, z: 0.4 }]
        );
        assert_eq!(lt.current(), Some(Layer { index: 1, z: 0.4 }));
    }
}
