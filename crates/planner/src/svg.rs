//! SVG drawing of one layer of a paths.txt/corners.txt print, readable on
//! its own: an opaque page with a visible title (file, layer, Z, algorithm,
//! counts of nodes, edges, travels and U-turns), X/Y axes with ticks in mm,
//! a scale bar, and a legend. The frame is the whole print's (every layer
//! drawn at the same scale and place, or the printer's bed), so pictures of
//! two layers can be laid over each other.
//!
//! What a layer shows: the cell walls (every edge the path extrudes) as
//! thin dark lines; each pass along a wall beside it, on the right-hand
//! side of its direction of travel (so the two passes of a wall printed
//! both ways lie on either side of it), coloured by its place in the path
//! from blue (start) to red (end); fast travels dashed; U-turns circled;
//! the start a green disc and the end a black square.
//!
//! The page layout (a [`Layout`]) is shared with [`crate::html`], whose
//! script draws the same layer parts from the plan's numbers.

use crate::PlanError;
use gcz_paths::{Geometry, PathFile, Step};
use std::fmt::Write;

/// What the title says beyond the layer's own numbers, and the frame.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions {
    /// The plan's name in the title (e.g. its directory).
    pub file: String,
    /// The traversal algorithm, when known (metrics.json's report).
    pub algorithm: Option<String>,
    /// The bed as a rectangle in the plan's coordinates (`[x0, y0]`,
    /// `[x1, y1]`), with its size in the label: drawn, and the frame.
    pub bed: Option<([f64; 2], [f64; 2])>,
    /// Added to the plan's coordinates on the axes (the placement's shift,
    /// so that the axes read the printer's coordinates, as in plan.gcode).
    pub axis_shift: [f64; 2],
}

/// The counts the title gives for a layer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct LayerCounts {
    /// Distinct nodes the path visits.
    pub nodes: usize,
    /// Distinct edges it extrudes (each wall once).
    pub edges: usize,
    /// Fast travels inside the layer.
    pub travels: usize,
    /// U-turns (u -> v -> u, both extruding).
    pub u_turns: usize,
}

/// One move of a layer's path: from, to, is it a fast travel.
pub(crate) type Move = (u32, u32, bool);

pub(crate) fn moves(g: &Geometry) -> Vec<Move> {
    let mut out = Vec::new();
    let mut prev: Option<u32> = None;
    let mut travel = false;
    for st in &g.path {
        match *st {
            Step::Travel => travel = true,
            Step::Node(n) => {
                if let Some(p) = prev {
                    out.push((p, n, travel));
                }
                travel = false;
                prev = Some(n);
            }
        }
    }
    out
}

/// The title's counts of one layer.
pub fn counts(g: &Geometry) -> LayerCounts {
    let mv = moves(g);
    let nodes: std::collections::HashSet<u32> = g
        .path
        .iter()
        .filter_map(|s| match s {
            Step::Node(n) => Some(*n),
            Step::Travel => None,
        })
        .collect();
    let edges: std::collections::HashSet<(u32, u32)> = mv
        .iter()
        .filter(|m| !m.2)
        .map(|&(a, b, _)| (a.min(b), a.max(b)))
        .collect();
    LayerCounts {
        nodes: nodes.len(),
        edges: edges.len(),
        travels: mv.iter().filter(|m| m.2).count(),
        u_turns: mv
            .windows(2)
            .filter(|w| !w[0].2 && !w[1].2 && w[0].1 == w[1].0 && w[0].0 == w[1].1)
            .count(),
    }
}

/// Page geometry: the frame in mm mapped to pixels, y up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// The frame, mm.
    pub lo: [f64; 2],
    pub hi: [f64; 2],
    /// Pixels per mm.
    pub scale: f64,
    /// The plot area's top-left corner and size, px.
    pub left: f64,
    pub top: f64,
    pub plot_w: f64,
    pub plot_h: f64,
    /// The page, px.
    pub width: f64,
    pub height: f64,
}

const PLOT_MAX: f64 = 760.0;
const MARGIN_LEFT: f64 = 64.0;
const MARGIN_TOP: f64 = 62.0;
const MARGIN_BOTTOM: f64 = 56.0;
const LEGEND_W: f64 = 250.0;
const LEGEND_H: f64 = 300.0;
/// Width of the band either side of a wall that a pass is drawn in, px.
pub(crate) const PASS_OFFSET: f64 = 2.0;

impl Layout {
    /// The layout of the whole print `pf`: the box of every layer's nodes
    /// (with a 4 % margin), or the bed when `opts` has one.
    pub fn of(pf: &PathFile, opts: &RenderOptions) -> Layout {
        let (lo, hi) = match opts.bed {
            Some((a, b)) => (a, b),
            None => {
                let mut lo = [f64::INFINITY; 2];
                let mut hi = [f64::NEG_INFINITY; 2];
                let mut seen = std::collections::HashSet::new();
                for l in &pf.layers {
                    // 2.5D runs share one table: look at it once
                    if !seen.insert(std::sync::Arc::as_ptr(&l.geometry)) {
                        continue;
                    }
                    for p in l.geometry.nodes.iter().flatten() {
                        let q = [p.x.value(), p.y.value()];
                        for k in 0..2 {
                            lo[k] = lo[k].min(q[k]);
                            hi[k] = hi[k].max(q[k]);
                        }
                    }
                }
                if !lo[0].is_finite() {
                    ([0.0, 0.0], [1.0, 1.0])
                } else {
                    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1.0);
                    let pad = 0.04 * size;
                    ([lo[0] - pad, lo[1] - pad], [hi[0] + pad, hi[1] + pad])
                }
            }
        };
        let fw = (hi[0] - lo[0]).max(1e-3);
        let fh = (hi[1] - lo[1]).max(1e-3);
        let scale = (PLOT_MAX / fw).min(PLOT_MAX / fh);
        let (plot_w, plot_h) = (fw * scale, fh * scale);
        Layout {
            lo,
            hi,
            scale,
            left: MARGIN_LEFT,
            top: MARGIN_TOP,
            plot_w,
            plot_h,
            width: (MARGIN_LEFT + plot_w + LEGEND_W).round(),
            height: (MARGIN_TOP + plot_h.max(LEGEND_H) + MARGIN_BOTTOM).round(),
        }
    }

    /// A point in mm to pixels.
    pub fn px(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.left + (p[0] - self.lo[0]) * self.scale,
            self.top + (self.hi[1] - p[1]) * self.scale,
        ]
    }

    /// The `viewBox` (and size) of every page of this print.
    pub fn view_box(&self) -> String {
        format!("0 0 {} {}", self.width, self.height)
    }
}

/// The "nice" step (1, 2 or 5 times a power of ten) nearest above `raw`.
pub(crate) fn nice_step(raw: f64) -> f64 {
    let raw = raw.max(1e-6);
    let p = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * p >= raw {
            return m * p;
        }
    }
    10.0 * p
}

/// A number for a label: no trailing zeros.
fn num(v: f64) -> String {
    let s = format!("{:.3}", v);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// Escapes text for XML content and attributes.
pub(crate) fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' => o.push(' '),
            c => o.push(c),
        }
    }
    o
}

/// The page's opening tag, background, frame, bed, axes, scale bar and
/// legend: everything that does not change from layer to layer.
pub(crate) fn page_start(l: &Layout, opts: &RenderOptions, s: &mut String) {
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{}" width="{}" height="{}" font-family="DejaVu Sans, Arial, sans-serif" font-size="12">"#,
        l.view_box(),
        l.width,
        l.height
    );
    let _ = writeln!(
        s,
        r##"<rect id="background" x="0" y="0" width="{}" height="{}" fill="#ffffff"/>"##,
        l.width, l.height
    );
    // plot area
    let _ = writeln!(
        s,
        r##"<rect id="plot-area" x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#fbfbfb" stroke="#888" stroke-width="1"/>"##,
        l.left, l.top, l.plot_w, l.plot_h
    );
    if let Some((a, b)) = opts.bed {
        let p = l.px([a[0], b[1]]);
        let q = l.px([b[0], a[1]]);
        let _ = writeln!(
            s,
            r##"<g id="bed"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#7a7" stroke-width="2" stroke-dasharray="8 4"/><text x="{:.1}" y="{:.1}" fill="#575">bed {} x {} mm</text></g>"##,
            p[0],
            p[1],
            q[0] - p[0],
            q[1] - p[1],
            p[0] + 6.0,
            p[1] + 16.0,
            num(b[0] - a[0]),
            num(b[1] - a[1])
        );
    }
    axes(l, opts.axis_shift, s);
    scale_bar(l, s);
    legend(l, s);
}

fn axes(l: &Layout, shift: [f64; 2], s: &mut String) {
    let _ = writeln!(
        s,
        r##"<g id="axes" stroke="#444" stroke-width="1" fill="#222">"##
    );
    let step_x = nice_step((l.hi[0] - l.lo[0]) / 8.0);
    let step_y = nice_step((l.hi[1] - l.lo[1]) / 8.0);
    let bottom = l.top + l.plot_h;
    // ticks at round numbers of the shown coordinates (plan + shift)
    let mut x = ((l.lo[0] + shift[0]) / step_x).ceil() * step_x;
    while x <= l.hi[0] + shift[0] + 1e-9 {
        let p = l.px([x - shift[0], l.lo[1]]);
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}"/><text x="{:.1}" y="{:.1}" text-anchor="middle" stroke="none">{}</text>"#,
            p[0],
            bottom,
            p[0],
            bottom + 5.0,
            p[0],
            bottom + 18.0,
            num(x)
        );
        x += step_x;
    }
    let mut y = ((l.lo[1] + shift[1]) / step_y).ceil() * step_y;
    while y <= l.hi[1] + shift[1] + 1e-9 {
        let p = l.px([l.lo[0], y - shift[1]]);
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}"/><text x="{:.1}" y="{:.1}" text-anchor="end" stroke="none">{}</text>"#,
            l.left - 5.0,
            p[1],
            l.left,
            p[1],
            l.left - 8.0,
            p[1] + 4.0,
            num(y)
        );
        y += step_y;
    }
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle" stroke="none">X (mm)</text>"#,
        l.left + l.plot_w / 2.0,
        bottom + 36.0
    );
    let _ = writeln!(
        s,
        r#"<text x="14" y="{:.1}" text-anchor="middle" stroke="none" transform="rotate(-90 14 {:.1})">Y (mm)</text>"#,
        l.top + l.plot_h / 2.0,
        l.top + l.plot_h / 2.0
    );
    let _ = writeln!(s, "</g>");
}

fn scale_bar(l: &Layout, s: &mut String) {
    // about a fifth of the plot's width, a nice length
    let len = nice_step((l.hi[0] - l.lo[0]) / 6.0);
    let px = len * l.scale;
    let x0 = l.left + l.plot_w + 20.0;
    let y0 = l.top + l.plot_h.max(LEGEND_H) + 14.0;
    let _ = writeln!(
        s,
        r##"<g id="scale-bar"><rect x="{x0:.1}" y="{:.1}" width="{px:.1}" height="6" fill="#222"/><text x="{:.1}" y="{:.1}" text-anchor="middle">{} mm</text></g>"##,
        y0 - 6.0,
        x0 + px / 2.0,
        y0 + 14.0,
        num(len)
    );
}

fn legend(l: &Layout, s: &mut String) {
    let x = l.left + l.plot_w + 18.0;
    let y = l.top + 4.0;
    let _ = writeln!(
        s,
        r##"<g id="legend" font-size="12" fill="#222"><text x="{x:.1}" y="{:.1}" font-weight="bold">Legend</text>"##,
        y + 10.0
    );
    // the colour ramp of the path order
    let _ = writeln!(
        s,
        r##"<defs><linearGradient id="ramp" x1="0" x2="1" y1="0" y2="0"><stop offset="0" stop-color="hsl(240,90%,45%)"/><stop offset="0.25" stop-color="hsl(180,90%,45%)"/><stop offset="0.5" stop-color="hsl(120,90%,45%)"/><stop offset="0.75" stop-color="hsl(60,90%,45%)"/><stop offset="1" stop-color="hsl(0,90%,45%)"/></linearGradient></defs>"##
    );
    let _ = writeln!(
        s,
        r##"<text x="{x:.1}" y="{:.1}">path order (extruding)</text><rect id="legend-ramp" x="{x:.1}" y="{:.1}" width="150" height="12" fill="url(#ramp)" stroke="#444" stroke-width="0.5"/><text x="{x:.1}" y="{:.1}">first</text><text x="{:.1}" y="{:.1}" text-anchor="end">last</text>"##,
        y + 34.0,
        y + 40.0,
        y + 66.0,
        x + 150.0,
        y + 66.0
    );
    let row = |s: &mut String, k: usize, symbol: String, label: &str| {
        let yy = y + 92.0 + 26.0 * k as f64;
        let _ = writeln!(
            s,
            r#"<g transform="translate({x:.1},{yy:.1})">{symbol}<text x="40" y="4">{label}</text></g>"#
        );
    };
    row(
        s,
        0,
        r##"<line x1="0" y1="0" x2="30" y2="0" stroke="#333" stroke-width="0.9"/>"##.into(),
        "cell wall (extruded edge)",
    );
    row(
        s,
        1,
        format!(
            r##"<line x1="0" y1="{o}" x2="30" y2="{o}" stroke="hsl(200,90%,45%)" stroke-width="1.6"/><line x1="0" y1="-{o}" x2="30" y2="-{o}" stroke="hsl(20,90%,45%)" stroke-width="1.6"/><line x1="0" y1="0" x2="30" y2="0" stroke="#333" stroke-width="0.9"/>"##,
            o = PASS_OFFSET
        ),
        "its passes, right of travel",
    );
    row(
        s,
        2,
        r##"<line x1="0" y1="0" x2="30" y2="0" stroke="#111" stroke-width="1.5" stroke-dasharray="5 3"/>"##
            .into(),
        "fast travel (no extrusion)",
    );
    row(
        s,
        3,
        r##"<circle cx="15" cy="0" r="6" fill="none" stroke="#d0f" stroke-width="2"/>"##.into(),
        "U-turn",
    );
    row(
        s,
        4,
        r##"<circle cx="15" cy="0" r="5" fill="#0b0" stroke="#000" stroke-width="1"/>"##.into(),
        "start",
    );
    row(
        s,
        5,
        r##"<rect x="7" y="-8" width="16" height="16" fill="#000" stroke="#fff" stroke-width="1"/>"##
            .into(),
        "end (framing the start",
    );
    let _ = writeln!(
        s,
        r##"<text x="{:.1}" y="{:.1}">when the walk closes)</text><text x="{x:.1}" y="{:.1}" fill="#555">A wall printed twice (gcz plan</text><text x="{x:.1}" y="{:.1}" fill="#555">prints every wall so) shows both</text><text x="{x:.1}" y="{:.1}" fill="#555">passes, drawn apart.</text></g>"##,
        x + 40.0,
        y + 92.0 + 26.0 * 5.0 + 18.0,
        y + 262.0,
        y + 276.0,
        y + 290.0
    );
}

/// The title's two lines.
pub(crate) fn title_lines(
    opts: &RenderOptions,
    index: usize,
    total: usize,
    z: &str,
    c: &LayerCounts,
) -> (String, String) {
    let file = if opts.file.is_empty() {
        "plan".to_string()
    } else {
        opts.file.clone()
    };
    (
        format!("{file}: layer {} of {total}, Z = {z} mm", index + 1),
        format!(
            "algorithm: {} \u{b7} nodes: {} \u{b7} edges: {} \u{b7} travels: {} \u{b7} U-turns: {}",
            opts.algorithm.as_deref().unwrap_or("unknown"),
            c.nodes,
            c.edges,
            c.travels,
            c.u_turns
        ),
    )
}

/// The parts of one layer: walls, passes, travels, U-turns, start, end.
fn layer_parts(l: &Layout, g: &Geometry, s: &mut String) {
    let pos = |n: u32| -> Option<[f64; 2]> { g.node(n).map(|p| l.px([p.x.value(), p.y.value()])) };
    let mv = moves(g);
    // walls, once each
    let _ = writeln!(
        s,
        r##"<g id="walls" stroke="#333" stroke-width="0.9" stroke-linecap="round">"##
    );
    let mut walls = std::collections::HashSet::new();
    for &(a, b, t) in &mv {
        if !t && walls.insert((a.min(b), a.max(b))) {
            if let (Some(p), Some(q)) = (pos(a), pos(b)) {
                let _ = writeln!(
                    s,
                    r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}"/>"#,
                    p[0], p[1], q[0], q[1]
                );
            }
        }
    }
    let _ = writeln!(s, "</g>");
    // passes, each on the right of its direction (a second pass in the
    // same direction as the first goes on the left)
    let n = mv.iter().filter(|m| !m.2).count().max(1);
    let _ = writeln!(
        s,
        r#"<g id="passes" stroke-width="1.6" stroke-linecap="butt">"#
    );
    let mut first_dir: std::collections::HashMap<(u32, u32), u32> = Default::default();
    let mut k = 0usize;
    for &(a, b, t) in &mv {
        if t {
            continue;
        }
        let key = (a.min(b), a.max(b));
        let side = match first_dir.get(&key) {
            Some(&from) if from == a => -1.0,
            Some(_) => 1.0,
            None => {
                first_dir.insert(key, a);
                1.0
            }
        };
        let hue = 240.0 * (1.0 - k as f64 / n as f64);
        k += 1;
        let (Some(p), Some(q)) = (pos(a), pos(b)) else {
            continue;
        };
        let d = [q[0] - p[0], q[1] - p[1]];
        let len = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-9);
        // screen y points down: the right of (dx, dy) is (-dy, dx)
        let o = [
            -d[1] / len * PASS_OFFSET * side,
            d[0] / len * PASS_OFFSET * side,
        ];
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="hsl({hue:.0},90%,45%)"/>"#,
            p[0] + o[0],
            p[1] + o[1],
            q[0] + o[0],
            q[1] + o[1]
        );
    }
    let _ = writeln!(s, "</g>");
    let _ = writeln!(
        s,
        r##"<g id="travels" stroke="#111" stroke-width="1.5" stroke-dasharray="5 3">"##
    );
    for &(a, b, t) in &mv {
        if let (true, Some(p), Some(q)) = (t, pos(a), pos(b)) {
            let _ = writeln!(
                s,
                r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}"/>"#,
                p[0], p[1], q[0], q[1]
            );
        }
    }
    let _ = writeln!(s, "</g>");
    let _ = writeln!(
        s,
        r##"<g id="u-turns" fill="none" stroke="#d0f" stroke-width="2">"##
    );
    for w in mv.windows(2) {
        let (a, b, t1) = w[0];
        let (b2, c, t2) = w[1];
        if !t1 && !t2 && b == b2 && a == c {
            if let Some(p) = pos(b) {
                let _ = writeln!(s, r#"<circle cx="{:.1}" cy="{:.1}" r="6"/>"#, p[0], p[1]);
            }
        }
    }
    let _ = writeln!(s, "</g>");
    let nodes = || {
        g.path.iter().filter_map(|st| match st {
            Step::Node(n) => pos(*n),
            Step::Travel => None,
        })
    };
    if let Some(p) = nodes().next_back() {
        let _ = writeln!(
            s,
            r##"<rect id="end" x="{:.1}" y="{:.1}" width="16" height="16" fill="#000" stroke="#fff" stroke-width="1"><title>end</title></rect>"##,
            p[0] - 8.0,
            p[1] - 8.0
        );
    }
    if let Some(p) = nodes().next() {
        let _ = writeln!(
            s,
            r##"<circle id="start" cx="{:.1}" cy="{:.1}" r="5" fill="#0b0" stroke="#000" stroke-width="1"><title>start</title></circle>"##,
            p[0], p[1]
        );
    }
}

/// Renders layer `index` (0-based) of `pf` in the frame of the whole
/// print, with the title, axes, scale bar and legend.
pub fn render_layer_with(
    pf: &PathFile,
    index: usize,
    opts: &RenderOptions,
) -> Result<String, PlanError> {
    let layer = pf.layers.get(index).ok_or_else(|| {
        PlanError::Input(format!(
            "layer {} does not exist (the print has {} layers)",
            index + 1,
            pf.layers.len()
        ))
    })?;
    let l = Layout::of(pf, opts);
    let c = counts(&layer.geometry);
    let (t1, t2) = title_lines(opts, index, pf.layers.len(), layer.z.text(), &c);
    let mut s = String::new();
    page_start(&l, opts, &mut s);
    let _ = writeln!(s, "<title>{}; {}</title>", esc(&t1), esc(&t2));
    let _ = writeln!(
        s,
        r#"<g id="title"><text x="{:.1}" y="24" font-size="16" font-weight="bold">{}</text><text x="{:.1}" y="44" font-size="13">{}</text></g>"#,
        l.left,
        esc(&t1),
        l.left,
        esc(&t2)
    );
    let _ = writeln!(s, r#"<g id="layer" data-layer="{}">"#, index + 1);
    layer_parts(&l, &layer.geometry, &mut s);
    let _ = writeln!(s, "</g>\n<!-- u-turns: {} -->\n</svg>", c.u_turns);
    Ok(s)
}

/// [`render_layer_with`] with no file name, algorithm or bed.
pub fn render_layer(pf: &PathFile, index: usize) -> Result<String, PlanError> {
    render_layer_with(pf, index, &RenderOptions::default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_travels_and_uturns() {
        // thesis example path 1-2-0-2-1 G 3-2-3: U-turns at 0 (2-0-2), 2 (3-2-3)
        let pf = PathFile::read(
            b"1 2 0 2 1 G 3 2 3\n",
            b"1.25,2.75 2.25,3.50 1.75,2.00 3.00,1.50 5.00\n",
        )
        .unwrap();
        let svg = render_layer(&pf, 0).unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("stroke-dasharray"));
        assert!(svg.contains("<!-- u-turns: 2 -->"), "{svg}");
        assert_eq!(
            counts(&pf.layers[0].geometry),
            LayerCounts {
                nodes: 4,
                edges: 3,
                travels: 1,
                u_turns: 2
            }
        );
        assert!(svg.contains("layer 1 of 1, Z = 5.00 mm"), "{svg}");
        assert!(svg.contains("nodes: 4 \u{b7} edges: 3 \u{b7} travels: 1 \u{b7} U-turns: 2"));
        assert!(render_layer(&pf, 1).is_err());
    }

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(3.2), 5.0);
        assert_eq!(nice_step(0.7), 1.0);
        assert_eq!(nice_step(11.0), 20.0);
        assert_eq!(nice_step(20.0), 20.0);
        assert_eq!(num(2.500), "2.5");
        assert_eq!(num(-0.0001), "0");
    }

    #[test]
    fn the_layout_maps_the_frame_onto_the_plot() {
        let pf = PathFile::read(b"0 1\n0 1\n", b"0,0 10,5 1\n0,0 20,10 2\n").unwrap();
        let l = Layout::of(&pf, &RenderOptions::default());
        // the whole print's box, 20 x 10 mm, with 4 % of 20 mm either side
        assert_eq!(l.lo, [-0.8, -0.8]);
        assert_eq!(l.hi, [20.8, 10.8]);
        let p = l.px([-0.8, 10.8]);
        assert!((p[0] - l.left).abs() < 1e-9 && (p[1] - l.top).abs() < 1e-9);
        let q = l.px([20.8, -0.8]);
        assert!((q[0] - (l.left + l.plot_w)).abs() < 1e-9);
        assert!((q[1] - (l.top + l.plot_h)).abs() < 1e-9);
        assert!((l.plot_w - PLOT_MAX).abs() < 1e-9);
    }
}
