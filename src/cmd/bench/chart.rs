//! The frontier as an SVG chart: one point per method, median decode speed
//! (logarithmic x) against median size relative to `xz -9e` (y, smaller is
//! better), gcz's methods in one colour and the others in another.

use std::fmt::Write;

use super::methods::REFERENCE;
use super::Summary;

const W: f64 = 760.0;
const H: f64 = 480.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 80.0;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The chart of the methods that have a decode speed and a size ratio.
pub fn frontier_svg(frontier: &[Summary], machine: &str, date: &str) -> String {
    let by_xz = frontier.iter().any(|s| s.median_ratio_xz.is_some());
    let pts: Vec<(&str, f64, f64)> = frontier
        .iter()
        .filter_map(|s| {
            let y = if by_xz {
                s.median_ratio_xz?
            } else {
                1.0 / s.median_ratio_original.max(1e-9)
            };
            let x = s.median_decode_mb_s.filter(|x| *x > 0.0)?;
            Some((s.method.as_str(), x, y))
        })
        .collect();
    let (mut x0, mut x1) = (f64::MAX, f64::MIN);
    let mut y1 = 0.0f64;
    for &(_, x, y) in &pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    if pts.is_empty() {
        (x0, x1, y1) = (1.0, 10.0, 1.0);
    }
    // Whole decades around the speeds; y from 0 to a tenth past the largest.
    let (d0, d1) = (
        x0.log10().floor(),
        x1.log10().ceil().max(x0.log10().floor() + 1.0),
    );
    let ytop = ((y1 * 1.1) * 10.0).ceil() / 10.0;
    let pw = W - LEFT - RIGHT;
    let ph = H - TOP - BOTTOM;
    let sx = |x: f64| LEFT + (x.log10() - d0) / (d1 - d0) * pw;
    let sy = |y: f64| TOP + ph - y / ytop * ph;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
    let ylabel = if by_xz {
        format!("median size / {REFERENCE} (lower is smaller)")
    } else {
        "median size / original".to_string()
    };
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="14">gcz bench: size against decode speed ({}, {})</text>"#,
        W / 2.0,
        esc(date),
        esc(machine)
    );
    // Grid and ticks.
    let mut d = d0;
    while d <= d1 + 1e-9 {
        for m in [1.0, 2.0, 5.0] {
            let v = 10f64.powf(d) * m;
            if v.log10() > d1 + 1e-9 {
                break;
            }
            let x = sx(v);
            let _ = writeln!(
                s,
                r##"<line x1="{x:.1}" y1="{TOP}" x2="{x:.1}" y2="{:.1}" stroke="#ddd"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
                TOP + ph,
                TOP + ph + 16.0,
                if v >= 1.0 {
                    format!("{v:.0}")
                } else {
                    format!("{v}")
                }
            );
        }
        d += 1.0;
    }
    let steps = (ytop / 0.1).round() as usize;
    let every = steps.div_ceil(10).max(1);
    for i in (0..=steps).step_by(every) {
        let v = i as f64 * 0.1;
        let y = sy(v);
        let _ = writeln!(
            s,
            r##"<line x1="{LEFT}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end">{v:.1}</text>"##,
            LEFT + pw,
            LEFT - 6.0,
            y + 4.0
        );
    }
    if by_xz && ytop >= 1.0 {
        let y = sy(1.0);
        let _ = writeln!(
            s,
            r##"<line x1="{LEFT}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#999" stroke-dasharray="4 3"/>"##,
            LEFT + pw
        );
    }
    let _ = writeln!(
        s,
        r#"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">median decode speed, MB/s of G-code per CPU second (log scale)</text>"#,
        LEFT + pw / 2.0,
        H - BOTTOM + 40.0
    );
    let _ = writeln!(
        s,
        r#"<text transform="translate(16 {:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        TOP + ph / 2.0,
        esc(&ylabel)
    );
    // Labels: the first of four places around the point (right above,
    // right below, left above, left below) that overlaps no label placed
    // before and no point; text width estimated at 6.2 px per character.
    let centres: Vec<(f64, f64)> = pts.iter().map(|&(_, x, y)| (sx(x), sy(y))).collect();
    let mut placed: Vec<[f64; 4]> = Vec::new();
    for (&(name, x, y), &(px, py)) in pts.iter().zip(&centres) {
        let ours = name.starts_with("gcz");
        let colour = if ours { "#c0392b" } else { "#2c3e50" };
        let w = name.chars().count() as f64 * 6.2;
        let boxes = [
            [px + 6.0, py - 17.0, w, 12.0],
            [px + 6.0, py + 5.0, w, 12.0],
            [px - 6.0 - w, py - 17.0, w, 12.0],
            [px - 6.0 - w, py + 5.0, w, 12.0],
        ];
        let clear = |b: &[f64; 4]| {
            let hit = |o: &[f64; 4]| {
                b[0] < o[0] + o[2] && o[0] < b[0] + b[2] && b[1] < o[1] + o[3] && o[1] < b[1] + b[3]
            };
            !placed.iter().any(hit)
                && !centres
                    .iter()
                    .any(|&(cx, cy)| hit(&[cx - 4.0, cy - 4.0, 8.0, 8.0]))
        };
        let b = *boxes.iter().find(|b| clear(b)).unwrap_or(&boxes[0]);
        placed.push(b);
        let _ = writeln!(
            s,
            r#"<circle cx="{px:.1}" cy="{py:.1}" r="4" fill="{colour}"><title>{}: {y:.3}, {x:.1} MB/s</title></circle><text x="{:.1}" y="{:.1}" fill="{colour}" font-size="11">{}</text>"#,
            esc(name),
            b[0],
            b[1] + 10.0,
            esc(name)
        );
    }
    let _ = writeln!(
        s,
        r##"<text x="{LEFT}" y="{:.1}" font-size="11" fill="#555">Each point: medians over the files of one gcz bench run; CPU time of each tool's process. Down and right is better.</text>"##,
        H - 12.0
    );
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(name: &str, ratio: f64, dec: f64) -> Summary {
        Summary {
            method: name.into(),
            files: 1,
            total_size: 1,
            median_ratio_xz: Some(ratio),
            total_ratio_xz: Some(ratio),
            median_ratio_original: 10.0,
            median_encode_mb_s: 1.0,
            median_decode_mb_s: Some(dec),
        }
    }

    #[test]
    fn points_land_where_their_numbers_say() {
        let f = [
            summary("gcz default", 0.5, 10.0),
            summary("xz -9e", 1.0, 100.0),
        ];
        let svg = frontier_svg(&f, "m", "2026-12-22");
        let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
        let circles: Vec<_> = doc
            .descendants()
            .filter(|n| n.has_tag_name("circle"))
            .collect();
        assert_eq!(circles.len(), 2);
        let c = |i: usize, a: &str| circles[i].attribute(a).unwrap().parse::<f64>().unwrap();
        // Decades 10..100: the points sit on the plot's left and right edges.
        assert!((c(0, "cx") - LEFT).abs() < 0.1);
        assert!((c(1, "cx") - (W - RIGHT)).abs() < 0.1);
        // y: 0 at the bottom, 1.1 at the top; 0.5 lower down than 1.0.
        let ph = H - TOP - BOTTOM;
        assert!((c(0, "cy") - (TOP + ph - 0.5 / 1.1 * ph)).abs() < 0.1);
        assert!(c(0, "cy") > c(1, "cy"));
    }

    #[test]
    fn methods_without_a_decode_speed_are_left_out() {
        let mut b = summary("bgcode", 0.9, 1.0);
        b.median_decode_mb_s = None;
        let svg = frontier_svg(&[b], "m", "d");
        assert!(!svg.contains("<circle"));
        roxmltree::Document::parse(&svg).expect("well-formed SVG");
    }
}
