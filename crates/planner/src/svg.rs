//! SVG drawing of one layer of a paths.txt/corners.txt print: the cell
//! walls (every edge the path extrudes, in light grey), the path in order
//! (colour ramp from blue at the start to red at the end, drawn slightly
//! inset so both passes of a doubled edge show), fast travels dashed, and
//! U-turns marked with a circle at the node where the path turns back.

use crate::PlanError;
use gcz_paths::{PathFile, Step};
use std::fmt::Write;

/// Renders layer `index` (0-based) of `pf`.
pub fn render_layer(pf: &PathFile, index: usize) -> Result<String, PlanError> {
    let layer = pf.layers.get(index).ok_or_else(|| {
        PlanError::Invalid(format!(
            "layer {} does not exist (the print has {} layers)",
            index + 1,
            pf.layers.len()
        ))
    })?;
    let g = &layer.geometry;
    let pos = |n: u32| -> Option<[f64; 2]> { g.node(n).map(|p| [p.x.value(), p.y.value()]) };
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in g.nodes.iter().flatten() {
        let q = [p.x.value(), p.y.value()];
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    if !lo[0].is_finite() {
        lo = [0.0, 0.0];
        hi = [1.0, 1.0];
    }
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-3);
    let pad = 0.03 * size;
    let stroke = size / 800.0;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{} {} {} {}" width="800" height="{}">"#,
        lo[0] - pad,
        -(hi[1] + pad),
        hi[0] - lo[0] + 2.0 * pad,
        hi[1] - lo[1] + 2.0 * pad,
        (800.0 * (hi[1] - lo[1] + 2.0 * pad) / (hi[0] - lo[0] + 2.0 * pad)).round()
    );
    let _ = writeln!(
        s,
        "<title>layer {} z={} ({} steps)</title>",
        index + 1,
        layer.z.text(),
        g.path.len()
    );
    let _ = writeln!(s, r#"<g transform="scale(1,-1)" stroke-linecap="round">"#);
    // moves: (from, to, is_travel)
    let mut moves: Vec<(u32, u32, bool)> = Vec::new();
    let mut prev: Option<u32> = None;
    let mut travel = false;
    for st in &g.path {
        match *st {
            Step::Travel => travel = true,
            Step::Node(n) => {
                if let Some(p) = prev {
                    moves.push((p, n, travel));
                }
                travel = false;
                prev = Some(n);
            }
        }
    }
    // cell walls
    let _ = writeln!(s, r##"<g stroke="#ccc" stroke-width="{}">"##, 4.0 * stroke);
    let mut walls = std::collections::HashSet::new();
    for &(a, b, t) in &moves {
        if !t && walls.insert((a.min(b), a.max(b))) {
            if let (Some(p), Some(q)) = (pos(a), pos(b)) {
                let _ = writeln!(
                    s,
                    r#"<line x1="{}" y1="{}" x2="{}" y2="{}"/>"#,
                    p[0], p[1], q[0], q[1]
                );
            }
        }
    }
    let _ = writeln!(s, "</g>");
    // path in order
    let n = moves.len().max(1);
    let _ = writeln!(s, r#"<g stroke-width="{}">"#, 1.5 * stroke);
    let mut seen = std::collections::HashSet::new();
    for (k, &(a, b, t)) in moves.iter().enumerate() {
        let (Some(p), Some(q)) = (pos(a), pos(b)) else {
            continue;
        };
        if t {
            let _ = writeln!(
                s,
                r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#444" stroke-dasharray="{} {}"/>"##,
                p[0],
                p[1],
                q[0],
                q[1],
                6.0 * stroke,
                4.0 * stroke
            );
            continue;
        }
        // offset the second pass of an edge to the other side
        let second = !seen.insert((a.min(b), a.max(b)));
        let d = [q[0] - p[0], q[1] - p[1]];
        let len = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-12);
        let off = if second { -1.5 } else { 1.5 } * stroke;
        let o = [-d[1] / len * off, d[0] / len * off];
        let hue = 240.0 * (1.0 - k as f64 / n as f64);
        let _ = writeln!(
            s,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="hsl({hue:.0},90%,45%)"/>"#,
            p[0] + o[0],
            p[1] + o[1],
            q[0] + o[0],
            q[1] + o[1]
        );
    }
    let _ = writeln!(s, "</g>");
    // U-turns: u -> v -> u with both moves extruding
    let _ = writeln!(
        s,
        r##"<g fill="none" stroke="#d0f" stroke-width="{}">"##,
        2.0 * stroke
    );
    let mut uturns = 0;
    for w in moves.windows(2) {
        let (a, b, t1) = w[0];
        let (b2, c, t2) = w[1];
        if !t1 && !t2 && b == b2 && a == c {
            if let Some(p) = pos(b) {
                uturns += 1;
                let _ = writeln!(
                    s,
                    r#"<circle cx="{}" cy="{}" r="{}"/>"#,
                    p[0],
                    p[1],
                    8.0 * stroke
                );
            }
        }
    }
    let _ = writeln!(s, "</g>");
    // start marker
    if let Some(p) = g.path.iter().find_map(|st| match st {
        Step::Node(n) => pos(*n),
        Step::Travel => None,
    }) {
        let _ = writeln!(
            s,
            r##"<circle cx="{}" cy="{}" r="{}" fill="#00f"/>"##,
            p[0],
            p[1],
            6.0 * stroke
        );
    }
    let _ = writeln!(s, "</g>\n<!-- u-turns: {uturns} -->\n</svg>");
    Ok(s)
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
        assert!(render_layer(&pf, 1).is_err());
    }
}
