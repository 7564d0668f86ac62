//! The two-file format itself: the model ([`PathFile`], [`Layer`],
//! [`Geometry`], [`Step`], [`Point`], [`Coord`]), the strict reader and the
//! writer (thesis section 3.4 and Algorithm 8).

use std::fmt;
use std::sync::Arc;

/// One decimal number kept exactly as written ("3.50" stays "3.50"), with
/// its value.
///
/// Accepted text: an optional sign, then digits with at most one decimal
/// point and at least one digit (`5`, `-1.25`, `+0.5`, `.5`, `5.`). No
/// exponents, no `inf`/`nan`. Equality and hashing use the text, so `1.5`
/// and `1.50` are different coordinates for the format (they print
/// differently); compare [`Coord::value`] for numeric equality.
#[derive(Clone, Debug)]
pub struct Coord {
    text: Box<str>,
    value: f64,
}

impl PartialEq for Coord {
    fn eq(&self, other: &Self) -> bool {
        self.text == other.text
    }
}
impl Eq for Coord {}
impl std::hash::Hash for Coord {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.text.hash(state)
    }
}

/// Why a token is not a valid [`Coord`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum CoordError {
    #[error("empty number")]
    Empty,
    #[error("not a decimal number (allowed: optional sign, digits, one '.')")]
    Syntax,
    #[error("number too large")]
    Overflow,
}

impl Coord {
    /// Parses a decimal number, keeping its text.
    pub fn parse(text: &str) -> Result<Coord, CoordError> {
        let b = text.as_bytes();
        if b.is_empty() {
            return Err(CoordError::Empty);
        }
        let digits = match b[0] {
            b'+' | b'-' => &b[1..],
            _ => b,
        };
        let mut seen_digit = false;
        let mut seen_dot = false;
        for &c in digits {
            match c {
                b'0'..=b'9' => seen_digit = true,
                b'.' if !seen_dot => seen_dot = true,
                _ => return Err(CoordError::Syntax),
            }
        }
        if !seen_digit {
            return Err(CoordError::Syntax);
        }
        let value: f64 = text.parse().map_err(|_| CoordError::Syntax)?;
        if !value.is_finite() {
            return Err(CoordError::Overflow);
        }
        Ok(Coord {
            text: text.into(),
            value,
        })
    }

    /// Formats `value` with exactly `decimals` digits after the point
    /// (none and no point for 0). `None` for NaN and infinities. A result
    /// of "-0.00" is written "0.00".
    pub fn from_f64(value: f64, decimals: usize) -> Option<Coord> {
        if !value.is_finite() {
            return None;
        }
        let decimals = decimals.min(17);
        let mut text = format!("{value:.decimals$}");
        if text.starts_with('-') && text[1..].bytes().all(|c| c == b'0' || c == b'.') {
            text.remove(0);
        }
        let value = text.parse().ok()?;
        Some(Coord {
            text: text.into_boxed_str(),
            value,
        })
    }

    /// The exact text.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The numeric value of the text.
    pub fn value(&self) -> f64 {
        self.value
    }

    /// Digits after the decimal point in the text (`3.50` -> 2, `5` -> 0).
    pub fn decimals(&self) -> usize {
        match self.text.find('.') {
            Some(i) => self.text.len() - i - 1,
            None => 0,
        }
    }
}

impl fmt::Display for Coord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// The x,y of a node.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Point {
    pub x: Coord,
    pub y: Coord,
}

impl Point {
    /// Parses both coordinates (see [`Coord::parse`]).
    pub fn parse(x: &str, y: &str) -> Result<Point, CoordError> {
        Ok(Point {
            x: Coord::parse(x)?,
            y: Coord::parse(y)?,
        })
    }
}

/// One token of a paths.txt line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Step {
    /// Visit this node; consecutive nodes are joined by an extruded edge.
    Node(u32),
    /// `G`: a fast travel (no extrusion) from the node before to the node after.
    Travel,
}

/// The x,y content of a layer: its path and its node table. Shared (through
/// an [`Arc`]) between the layers of a 2.5D run, so a thousand repeated
/// layers cost one table.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Geometry {
    /// The paths.txt line.
    pub path: Vec<Step>,
    /// The corners.txt line without the height: index = node number,
    /// `None` = `x` (a number this layer does not use).
    pub nodes: Vec<Option<Point>>,
}

impl Geometry {
    /// The coordinates of node `n`, if the table has them.
    pub fn node(&self, n: u32) -> Option<&Point> {
        self.nodes.get(n as usize).and_then(|p| p.as_ref())
    }

    /// True for no path and no node (not even an `x`).
    pub fn is_empty(&self) -> bool {
        self.path.is_empty() && self.nodes.is_empty()
    }

    /// The path as segments: maximal runs of nodes between travels.
    pub fn segments(&self) -> impl Iterator<Item = &[Step]> {
        self.path
            .split(|s| *s == Step::Travel)
            .filter(|s| !s.is_empty())
    }
}

/// One line of each file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layer {
    pub geometry: Arc<Geometry>,
    /// The layer height (z) as written.
    pub z: Coord,
}

impl Layer {
    pub fn new(path: Vec<Step>, nodes: Vec<Option<Point>>, z: Coord) -> Layer {
        Layer {
            geometry: Arc::new(Geometry { path, nodes }),
            z,
        }
    }
    pub fn path(&self) -> &[Step] {
        &self.geometry.path
    }
    pub fn nodes(&self) -> &[Option<Point>] {
        &self.geometry.nodes
    }
}

/// Which of the two files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    Paths,
    Corners,
}

impl fmt::Display for FileKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FileKind::Paths => "paths.txt",
            FileKind::Corners => "corners.txt",
        })
    }
}

/// What is wrong (see [`ReadError`] for where).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ReadErrorKind {
    #[error("paths.txt has {paths} lines but corners.txt has {corners}; each layer is one line of each file")]
    LineCount { paths: usize, corners: usize },
    #[error("the line is not valid UTF-8 text")]
    NotUtf8,
    #[error("empty token: tokens are separated by exactly one space, with none at the start or end of the line")]
    EmptyToken,
    #[error("not a node number (a non-negative integer without leading zeros) or G")]
    BadNodeNumber,
    #[error(
        "a line cannot start with G: a travel goes from the node before it to the node after it"
    )]
    TravelAtStart,
    #[error(
        "a line cannot end with G: a travel goes from the node before it to the node after it"
    )]
    TravelAtEnd,
    #[error("two G in a row")]
    DoubleTravel,
    #[error("a segment of a single node has no edge to print (between two G, or at the start or end of the line)")]
    LoneNode,
    #[error("an edge from node {node} to itself")]
    SelfLoop { node: u32 },
    #[error("node {node} is used here but corners.txt line {line} gives it as x (absent)")]
    NodeAbsent { node: u32, line: usize },
    #[error("node {node} is used here but corners.txt line {line} lists only nodes 0..{count}")]
    NodeMissing {
        node: u32,
        line: usize,
        count: usize,
    },
    #[error(
        "paths.txt line {line} has a path but this line gives only a height: the nodes are missing"
    )]
    NodesMissing { line: usize },
    #[error("bad coordinate pair ({0}); expected x,y like 1.25,2.75 or x for an absent node")]
    BadPoint(String),
    #[error("the line is empty: the layer height (last token) is missing")]
    MissingHeight,
    #[error("the last token must be the layer height, a single number ({0})")]
    BadHeight(String),
}

/// A reading error: the file, the 1-based line and, where one is at fault,
/// the 1-based token index and its text (cut to 40 characters).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReadError {
    pub file: FileKind,
    pub line: usize,
    pub token: Option<(usize, String)>,
    pub kind: ReadErrorKind,
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let ReadErrorKind::LineCount { .. } = self.kind {
            return write!(f, "{}", self.kind);
        }
        write!(f, "{} line {}", self.file, self.line)?;
        if let Some((i, t)) = &self.token {
            write!(f, ", token {i} `{t}`")?;
        }
        write!(f, ": {}", self.kind)
    }
}

impl std::error::Error for ReadError {}

/// A model that cannot be written (the reader would refuse the result, or
/// read back something else).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ModelError {
    #[error("layer {layer} (1-based): {kind}")]
    Path { layer: usize, kind: ReadErrorKind },
    #[error("layer {layer} (1-based) is empty (no path, no nodes) but follows a non-empty layer: the format cannot tell it from a 2.5D repeat")]
    EmptyAfterNonEmpty { layer: usize },
}

/// The two files as one model: a list of layers.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PathFile {
    pub layers: Vec<Layer>,
}

fn cut(t: &str) -> String {
    if t.len() <= 40 {
        return t.to_string();
    }
    let mut end = 40;
    while !t.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}...", &t[..end])
}

/// Lines of a file: split on '\n', a final '\n' ends the last line (it does
/// not start an empty one), one trailing '\r' per line is dropped.
fn lines(bytes: &[u8]) -> impl Iterator<Item = &[u8]> {
    let body = bytes.strip_suffix(b"\n").unwrap_or(bytes);
    let none = bytes.is_empty();
    body.split(|&c| c == b'\n')
        .filter(move |_| !none)
        .map(|l| l.strip_suffix(b"\r").unwrap_or(l))
}

fn count_lines(bytes: &[u8]) -> usize {
    if bytes.is_empty() {
        return 0;
    }
    let n = bytes.iter().filter(|&&c| c == b'\n').count();
    if bytes.last() == Some(&b'\n') {
        n
    } else {
        n + 1
    }
}

/// Tokens separated by single spaces; an empty line has none.
fn tokens(line: &str) -> impl Iterator<Item = (usize, &str)> {
    let none = line.is_empty();
    line.split(' ')
        .filter(move |_| !none)
        .enumerate()
        .map(|(i, t)| (i + 1, t))
}

fn parse_node_number(t: &str) -> Option<u32> {
    let b = t.as_bytes();
    if b.is_empty() || !b.iter().all(u8::is_ascii_digit) || (b.len() > 1 && b[0] == b'0') {
        return None;
    }
    t.parse().ok()
}

/// Parses the corners.txt line: the node table and the height.
fn parse_corners(line: &str, lineno: usize) -> Result<(Vec<Option<Point>>, Coord), ReadError> {
    let err = |token: Option<(usize, &str)>, kind| ReadError {
        file: FileKind::Corners,
        line: lineno,
        token: token.map(|(i, t)| (i, cut(t))),
        kind,
    };
    let toks: Vec<(usize, &str)> = tokens(line).collect();
    let Some(&(hi, ht)) = toks.last() else {
        return Err(err(None, ReadErrorKind::MissingHeight));
    };
    let mut nodes = Vec::with_capacity(toks.len() - 1);
    for &(i, t) in &toks[..toks.len() - 1] {
        if t.is_empty() {
            return Err(err(Some((i, t)), ReadErrorKind::EmptyToken));
        }
        if t == "x" {
            nodes.push(None);
            continue;
        }
        let Some((x, y)) = t.split_once(',') else {
            return Err(err(
                Some((i, t)),
                ReadErrorKind::BadPoint("no comma".into()),
            ));
        };
        let p = Point::parse(x, y)
            .map_err(|e| err(Some((i, t)), ReadErrorKind::BadPoint(e.to_string())))?;
        nodes.push(Some(p));
    }
    if ht.is_empty() {
        return Err(err(Some((hi, ht)), ReadErrorKind::EmptyToken));
    }
    let z = Coord::parse(ht).map_err(|e| {
        let why = if ht.contains(',') || ht == "x" {
            "this looks like a node, so the height is missing".to_string()
        } else {
            e.to_string()
        };
        err(Some((hi, ht)), ReadErrorKind::BadHeight(why))
    })?;
    Ok((nodes, z))
}

/// Checks a path's structure (the rules the reader enforces) against a
/// node table; `Err((token index 1-based, kind))`.
fn check_path(
    path: &[Step],
    nodes: &[Option<Point>],
    corners_line: usize,
) -> Result<(), (usize, ReadErrorKind)> {
    let mut seg_len = 0usize;
    for (i, s) in path.iter().enumerate() {
        match *s {
            Step::Travel => {
                if i == 0 {
                    return Err((1, ReadErrorKind::TravelAtStart));
                }
                if path[i - 1] == Step::Travel {
                    return Err((i + 1, ReadErrorKind::DoubleTravel));
                }
                if i + 1 == path.len() {
                    return Err((i + 1, ReadErrorKind::TravelAtEnd));
                }
                if seg_len == 1 {
                    return Err((i, ReadErrorKind::LoneNode));
                }
                seg_len = 0;
            }
            Step::Node(n) => {
                match nodes.get(n as usize) {
                    None => {
                        return Err((
                            i + 1,
                            ReadErrorKind::NodeMissing {
                                node: n,
                                line: corners_line,
                                count: nodes.len(),
                            },
                        ))
                    }
                    Some(None) => {
                        return Err((
                            i + 1,
                            ReadErrorKind::NodeAbsent {
                                node: n,
                                line: corners_line,
                            },
                        ))
                    }
                    Some(Some(_)) => {}
                }
                if i > 0 && path[i - 1] == Step::Node(n) {
                    return Err((i + 1, ReadErrorKind::SelfLoop { node: n }));
                }
                seg_len += 1;
            }
        }
    }
    if seg_len == 1 {
        return Err((path.len(), ReadErrorKind::LoneNode));
    }
    Ok(())
}

/// Parses a paths.txt line's tokens (syntax only: numbers and `G`); the
/// node references are checked by [`check_path`].
pub(crate) fn parse_path_tokens(line: &str) -> Result<Vec<Step>, (usize, String, ReadErrorKind)> {
    let mut path = Vec::new();
    for (i, t) in tokens(line) {
        if t.is_empty() {
            return Err((i, cut(t), ReadErrorKind::EmptyToken));
        }
        if t == "G" {
            path.push(Step::Travel);
        } else {
            match parse_node_number(t) {
                Some(n) => path.push(Step::Node(n)),
                None => return Err((i, cut(t), ReadErrorKind::BadNodeNumber)),
            }
        }
    }
    Ok(path)
}

fn path_token_text(path: &[Step], i: usize) -> String {
    match path.get(i.wrapping_sub(1)) {
        Some(Step::Node(n)) => n.to_string(),
        Some(Step::Travel) => "G".into(),
        None => String::new(),
    }
}

impl PathFile {
    /// Reads the two files. Strict: every deviation from the format is an
    /// error naming the file, line and token. Memory is bounded by the
    /// input size (node tables are as long as the corners line; a 2.5D
    /// line shares the previous layer's geometry instead of copying it).
    pub fn read(paths: &[u8], corners: &[u8]) -> Result<PathFile, ReadError> {
        let (np, nc) = (count_lines(paths), count_lines(corners));
        if np != nc {
            return Err(ReadError {
                file: FileKind::Paths,
                line: np.min(nc) + 1,
                token: None,
                kind: ReadErrorKind::LineCount {
                    paths: np,
                    corners: nc,
                },
            });
        }
        let mut layers: Vec<Layer> = Vec::with_capacity(np);
        for (idx, (pl, cl)) in lines(paths).zip(lines(corners)).enumerate() {
            let lineno = idx + 1;
            let pl = std::str::from_utf8(pl).map_err(|_| ReadError {
                file: FileKind::Paths,
                line: lineno,
                token: None,
                kind: ReadErrorKind::NotUtf8,
            })?;
            let cl = std::str::from_utf8(cl).map_err(|_| ReadError {
                file: FileKind::Corners,
                line: lineno,
                token: None,
                kind: ReadErrorKind::NotUtf8,
            })?;
            let path = parse_path_tokens(pl).map_err(|(i, t, kind)| ReadError {
                file: FileKind::Paths,
                line: lineno,
                token: Some((i, t)),
                kind,
            })?;
            let (nodes, z) = parse_corners(cl, lineno)?;
            if path.is_empty() && nodes.is_empty() {
                // 2.5D: the previous layer's geometry at a new height (or an
                // empty first layer).
                let geometry = match layers.last() {
                    Some(prev) => Arc::clone(&prev.geometry),
                    None => Arc::new(Geometry::default()),
                };
                layers.push(Layer { geometry, z });
                continue;
            }
            if !path.is_empty() && nodes.is_empty() {
                return Err(ReadError {
                    file: FileKind::Corners,
                    line: lineno,
                    token: None,
                    kind: ReadErrorKind::NodesMissing { line: lineno },
                });
            }
            check_path(&path, &nodes, lineno).map_err(|(i, kind)| ReadError {
                file: FileKind::Paths,
                line: lineno,
                token: Some((i, path_token_text(&path, i))),
                kind,
            })?;
            layers.push(Layer {
                geometry: Arc::new(Geometry { path, nodes }),
                z,
            });
        }
        Ok(PathFile { layers })
    }

    /// Checks that [`PathFile::write`] produces files that read back as
    /// this model.
    pub fn validate(&self) -> Result<(), ModelError> {
        let mut prev_nonempty = false;
        for (i, layer) in self.layers.iter().enumerate() {
            let g = &layer.geometry;
            if g.is_empty() {
                if prev_nonempty {
                    return Err(ModelError::EmptyAfterNonEmpty { layer: i + 1 });
                }
                continue;
            }
            prev_nonempty = true;
            if !g.path.is_empty() && g.nodes.is_empty() {
                return Err(ModelError::Path {
                    layer: i + 1,
                    kind: ReadErrorKind::NodesMissing { line: i + 1 },
                });
            }
            check_path(&g.path, &g.nodes, i + 1)
                .map_err(|(_, kind)| ModelError::Path { layer: i + 1, kind })?;
        }
        Ok(())
    }

    /// The model moved by `(dx, dy)` mm in X/Y (z, paths and node numbers
    /// unchanged): each coordinate keeps its own number of decimals, so
    /// the shift is rounded to them. Layers that shared a node table still
    /// share one (2.5D lines stay 2.5D). `None` when a shifted value is not
    /// finite.
    pub fn translated(&self, dx: f64, dy: f64) -> Option<PathFile> {
        let shift = |c: &Coord, d: f64| Coord::from_f64(c.value() + d, c.decimals());
        let mut layers: Vec<Layer> = Vec::with_capacity(self.layers.len());
        for (i, layer) in self.layers.iter().enumerate() {
            let same = i > 0 && Arc::ptr_eq(&self.layers[i - 1].geometry, &layer.geometry);
            let geometry = match (same, layers.last()) {
                (true, Some(prev)) => Arc::clone(&prev.geometry),
                _ => {
                    let g = &layer.geometry;
                    let nodes = g
                        .nodes
                        .iter()
                        .map(|p| match p {
                            None => Some(None),
                            Some(p) => Some(Some(Point {
                                x: shift(&p.x, dx)?,
                                y: shift(&p.y, dy)?,
                            })),
                        })
                        .collect::<Option<Vec<_>>>()?;
                    Arc::new(Geometry {
                        path: g.path.clone(),
                        nodes,
                    })
                }
            };
            layers.push(Layer {
                geometry,
                z: layer.z.clone(),
            });
        }
        Some(PathFile { layers })
    }

    /// True when layer `i` is written as a 2.5D line: same path and same
    /// node table (text-exact) as layer `i - 1`.
    pub fn is_repeat(&self, i: usize) -> bool {
        match (
            i.checked_sub(1).and_then(|p| self.layers.get(p)),
            self.layers.get(i),
        ) {
            (Some(prev), Some(cur)) => {
                Arc::ptr_eq(&prev.geometry, &cur.geometry) || prev.geometry == cur.geometry
            }
            _ => false,
        }
    }

    /// Writes (paths.txt, corners.txt), every line ending in '\n'. A layer
    /// with the same geometry as the one before is written as a 2.5D line
    /// (empty paths line, height alone in corners). Fails when the model
    /// breaks a rule of the format (see [`PathFile::validate`]).
    pub fn write(&self) -> Result<(Vec<u8>, Vec<u8>), ModelError> {
        self.validate()?;
        let mut p = Vec::new();
        let mut c = Vec::new();
        for (i, layer) in self.layers.iter().enumerate() {
            write_layer(&mut p, &mut c, layer, self.is_repeat(i));
        }
        Ok((p, c))
    }
}

/// Appends one layer's lines (a 2.5D line when `repeat`).
pub(crate) fn write_layer(p: &mut Vec<u8>, c: &mut Vec<u8>, layer: &Layer, repeat: bool) {
    if !repeat {
        write_path_line(p, &layer.geometry.path);
        for node in &layer.geometry.nodes {
            match node {
                None => c.extend_from_slice(b"x "),
                Some(pt) => {
                    c.extend_from_slice(pt.x.text().as_bytes());
                    c.push(b',');
                    c.extend_from_slice(pt.y.text().as_bytes());
                    c.push(b' ');
                }
            }
        }
    }
    p.push(b'\n');
    c.extend_from_slice(layer.z.text().as_bytes());
    c.push(b'\n');
}

/// Checks one non-empty layer against the format's rules.
pub(crate) fn check_layer(g: &Geometry) -> Result<(), ReadErrorKind> {
    if !g.path.is_empty() && g.nodes.is_empty() {
        return Err(ReadErrorKind::NodesMissing { line: 0 });
    }
    check_path(&g.path, &g.nodes, 0).map_err(|(_, k)| k)
}

/// Appends a path as paths.txt tokens (no newline).
pub(crate) fn write_path_line(out: &mut Vec<u8>, path: &[Step]) {
    for (k, s) in path.iter().enumerate() {
        if k > 0 {
            out.push(b' ');
        }
        match s {
            Step::Travel => out.push(b'G'),
            Step::Node(n) => out.extend_from_slice(n.to_string().as_bytes()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(t: &str) -> Coord {
        Coord::parse(t).unwrap()
    }

    #[test]
    fn coord_keeps_text() {
        let a = c("3.50");
        assert_eq!(a.text(), "3.50");
        assert_eq!(a.value(), 3.5);
        assert_eq!(a.decimals(), 2);
        assert_ne!(a, c("3.5"));
        for ok in ["5", "-1.25", "+0.5", ".5", "5.", "-0.000", "007"] {
            assert_eq!(Coord::parse(ok).unwrap().text(), ok);
        }
        for bad in [
            "", "-", ".", "1e5", "inf", "nan", "1.2.3", "1,2", " 1", "x", "--1", "0x10",
        ] {
            assert!(Coord::parse(bad).is_err(), "{bad:?} accepted");
        }
        assert_eq!(Coord::parse(&"9".repeat(400)), Err(CoordError::Overflow));
    }

    #[test]
    fn translated_moves_xy_keeps_decimals_and_2_5d() {
        let pf = PathFile::read(
            b"1 2 0 2 1 G 3 2 3\n\n",
            b"1.25,2.75 2.25,3.50 1.75,2.00 3.00,1.50 5.00\n5.10\n",
        )
        .unwrap();
        let t = pf.translated(95.0, -1.0).unwrap();
        let (p, c) = t.write().unwrap();
        assert_eq!(p, b"1 2 0 2 1 G 3 2 3\n\n");
        assert_eq!(
            String::from_utf8(c).unwrap(),
            "96.25,1.75 97.25,2.50 96.75,1.00 98.00,0.50 5.00\n5.10\n"
        );
        assert!(Arc::ptr_eq(&t.layers[0].geometry, &t.layers[1].geometry));
        assert!(pf.translated(f64::INFINITY, 0.0).is_none());
    }

    #[test]
    fn coord_from_f64() {
        assert_eq!(Coord::from_f64(1.0 / 3.0, 3).unwrap().text(), "0.333");
        assert_eq!(Coord::from_f64(-0.0001, 2).unwrap().text(), "0.00");
        assert_eq!(Coord::from_f64(2.5, 0).unwrap().text(), "2");
        assert!(Coord::from_f64(f64::NAN, 2).is_none());
    }

    fn err(p: &str, c: &str) -> ReadError {
        PathFile::read(p.as_bytes(), c.as_bytes()).unwrap_err()
    }

    #[test]
    fn thesis_two_layers_read() {
        let pf = PathFile::read(
            b"1 2 0 2 1 G 3 2 3\n3 2 3\n",
            b"1.25,2.75 2.25,3.50 1.75,2.00 3.00,1.50 5.00\nx x 1.85,2.20 2.95,1.60 5.10\n",
        )
        .unwrap();
        assert_eq!(pf.layers.len(), 2);
        let l0 = &pf.layers[0];
        assert_eq!(l0.z.text(), "5.00");
        assert_eq!(l0.path().len(), 9);
        assert_eq!(l0.path()[5], Step::Travel);
        assert_eq!(l0.geometry.node(1).unwrap().y.text(), "3.50");
        let l1 = &pf.layers[1];
        assert_eq!(l1.nodes()[0], None);
        assert_eq!(l1.geometry.node(3).unwrap().x.text(), "2.95");
        assert_eq!(l1.geometry.segments().count(), 1);
        assert_eq!(l0.geometry.segments().count(), 2);
    }

    #[test]
    fn repeat_lines_share_geometry() {
        let pf = PathFile::read(b"0 1\n\n", b"0,0 1,1 0.2\n0.4\n").unwrap();
        assert!(Arc::ptr_eq(&pf.layers[0].geometry, &pf.layers[1].geometry));
        assert!(pf.is_repeat(1));
        assert!(!pf.is_repeat(0));
        let (p, c) = pf.write().unwrap();
        assert_eq!(p, b"0 1\n\n");
        assert_eq!(c, b"0,0 1,1 0.2\n0.4\n");
    }

    #[test]
    fn empty_and_crlf_and_no_final_newline() {
        assert_eq!(PathFile::read(b"", b"").unwrap().layers.len(), 0);
        let a = PathFile::read(b"0 1\r\n", b"0,0 1,1 0.2\r\n").unwrap();
        let b = PathFile::read(b"0 1", b"0,0 1,1 0.2").unwrap();
        assert_eq!(a, b);
        // An empty first layer, then its repeat.
        let e = PathFile::read(b"\n\n", b"0.2\n0.4\n").unwrap();
        assert!(e.layers.iter().all(|l| l.geometry.is_empty()));
        assert_eq!(
            e.write().unwrap(),
            (b"\n\n".to_vec(), b"0.2\n0.4\n".to_vec())
        );
        // Nodes without a path are kept.
        let n = PathFile::read(b"\n", b"1,2 x 0.2\n").unwrap();
        assert_eq!(n.layers[0].nodes().len(), 2);
    }

    #[test]
    fn errors_name_file_line_token() {
        let e = err("0 1\n0 5\n", "0,0 1,1 0.2\n0,0 1,1 x 0.4\n");
        assert_eq!(e.file, FileKind::Paths);
        assert_eq!(e.line, 2);
        assert_eq!(e.token, Some((2, "5".into())));
        assert!(matches!(
            e.kind,
            ReadErrorKind::NodeMissing {
                node: 5,
                count: 3,
                ..
            }
        ));
        assert_eq!(
            e.to_string(),
            "paths.txt line 2, token 2 `5`: node 5 is used here but corners.txt line 2 lists only nodes 0..3"
        );

        let e = err("0 2\n", "0,0 1,1 x 0.4\n");
        assert!(matches!(
            e.kind,
            ReadErrorKind::NodeAbsent { node: 2, line: 1 }
        ));
        assert_eq!(e.token, Some((2, "2".into())));

        assert_eq!(
            err("G 0 1\n", "0,0 1,1 1\n").kind,
            ReadErrorKind::TravelAtStart
        );
        assert_eq!(
            err("0 1 G\n", "0,0 1,1 1\n").kind,
            ReadErrorKind::TravelAtEnd
        );
        let e = err("0 1 G G 1 0\n", "0,0 1,1 1\n");
        assert_eq!(
            (e.kind, e.token),
            (ReadErrorKind::DoubleTravel, Some((4, "G".into())))
        );
        assert_eq!(
            err("0 1 G 1\n", "0,0 1,1 1\n").kind,
            ReadErrorKind::LoneNode
        );
        assert_eq!(err("0\n", "0,0 1,1 1\n").kind, ReadErrorKind::LoneNode);
        assert_eq!(
            err("0 G 0 1\n", "0,0 1,1 1\n").kind,
            ReadErrorKind::LoneNode
        );
        assert_eq!(
            err("0 1 1\n", "0,0 1,1 1\n").kind,
            ReadErrorKind::SelfLoop { node: 1 }
        );
        let e = err("0  1\n", "0,0 1,1 1\n");
        assert_eq!(
            (e.kind, e.token),
            (ReadErrorKind::EmptyToken, Some((2, "".into())))
        );
        assert_eq!(err("0 1 \n", "0,0 1,1 1\n").kind, ReadErrorKind::EmptyToken);
        assert_eq!(
            err("0 01\n", "0,0 1,1 1\n").kind,
            ReadErrorKind::BadNodeNumber
        );
        assert_eq!(
            err("0 -1\n", "0,0 1,1 1\n").kind,
            ReadErrorKind::BadNodeNumber
        );
        assert_eq!(
            err("0 g\n", "0,0 1,1 1\n").kind,
            ReadErrorKind::BadNodeNumber
        );
        assert_eq!(
            err("0 4294967296\n", "0,0 1,1 1\n").kind,
            ReadErrorKind::BadNodeNumber
        );
        // A huge node number costs nothing: it is checked against the line.
        let e = err("0 999999999\n", "0,0 1,1 1\n");
        assert!(matches!(
            e.kind,
            ReadErrorKind::NodeMissing {
                node: 999999999,
                ..
            }
        ));

        let e = err("0 1\n", "0,0 1;1 1\n");
        assert_eq!(
            (e.file, e.line, e.token.clone()),
            (FileKind::Corners, 1, Some((2, "1;1".into())))
        );
        assert!(matches!(e.kind, ReadErrorKind::BadPoint(_)));
        assert!(matches!(
            err("0 1\n", "0,0 11 1\n").kind,
            ReadErrorKind::BadPoint(_)
        ));
        assert!(matches!(
            err("0 1\n", "0,0 1,1,1 1\n").kind,
            ReadErrorKind::BadPoint(_)
        ));
        let e = err("0 1\n", "0,0 1,1\n");
        assert!(matches!(e.kind, ReadErrorKind::BadHeight(_)), "{e}");
        assert!(e.to_string().contains("height is missing"), "{e}");
        assert_eq!(err("\n", "\n").kind, ReadErrorKind::MissingHeight);
        assert!(matches!(
            err("\n", "abc\n").kind,
            ReadErrorKind::BadHeight(_)
        ));
        assert_eq!(
            err("0 1\n", "0.2\n").kind,
            ReadErrorKind::NodesMissing { line: 1 }
        );

        let e = err("0 1\n0 1\n", "0,0 1,1 1\n");
        assert_eq!(
            e.kind,
            ReadErrorKind::LineCount {
                paths: 2,
                corners: 1
            }
        );
        assert!(e
            .to_string()
            .contains("paths.txt has 2 lines but corners.txt has 1"));

        let e = PathFile::read(b"0 1\n", b"0,0 1,\xff 1\n").unwrap_err();
        assert_eq!(
            (e.file, e.kind),
            (FileKind::Corners, ReadErrorKind::NotUtf8)
        );

        let long = format!("0 {}\n", "7".repeat(100));
        let e = err(&long, "0,0 1\n");
        assert!(e.to_string().len() < 200);
    }

    #[test]
    fn write_refuses_what_read_would_not_give_back() {
        let l = |path: Vec<Step>, nodes: Vec<Option<Point>>| Layer::new(path, nodes, c("1"));
        let p = || Some(Point::parse("0", "0").unwrap());
        let q = || Some(Point::parse("1", "0").unwrap());
        let ok = PathFile {
            layers: vec![
                l(vec![], vec![]),
                l(vec![Step::Node(0), Step::Node(1)], vec![p(), q()]),
            ],
        };
        assert!(ok.write().is_ok());
        let bad = PathFile {
            layers: vec![
                l(vec![Step::Node(0), Step::Node(1)], vec![p(), q()]),
                l(vec![], vec![]),
            ],
        };
        assert_eq!(
            bad.write(),
            Err(ModelError::EmptyAfterNonEmpty { layer: 2 })
        );
        let bad = PathFile {
            layers: vec![l(vec![Step::Node(0), Step::Node(2)], vec![p(), q()])],
        };
        assert!(matches!(
            bad.write(),
            Err(ModelError::Path { layer: 1, .. })
        ));
    }
}
