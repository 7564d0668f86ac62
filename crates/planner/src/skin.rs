//! Solid skins: the bottom and top layers of a part filled with parallel
//! lines, so that a planned part comes out closed.
//!
//! A layer's *inner area* is the area inside its innermost perimeter shell
//! (the section itself without shells). Its *skin region* is the part of
//! the inner area that is not covered by every one of the `bottom` layers
//! below it and the `top` layers above it (a layer outside the part covers
//! nothing): the first and last layers of a part, and the area over an
//! overhang or under a surface. The region is filled with lines one line
//! width apart, along [`SkinOptions::angle`] on even layers and across it
//! on odd ones (0 and 90 degrees by default), joined
//! into zig-zags along the region's edge where the join stays inside it.
//!
//! The boolean operations (intersection of the layers around, difference
//! from the inner area, the insets) are `i_overlay`'s, the crate that
//! already makes the shells: it is exact on integer coordinates and keeps
//! holes and islands apart, which hand-written clipping of arbitrary STL
//! sections would not do reliably.

use crate::geom::Pt;
use crate::layer::{EdgeKind, LayerGraph};
use crate::solid::Section;
use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::single::SingleFloatOverlay;
use i_overlay::mesh::float::outline::offset::OutlineOffset;
use i_overlay::mesh::float::style::OutlineStyle;

/// Shapes as `i_overlay` gives them: each an outer contour then its holes.
pub type Shapes = Vec<Vec<Vec<Pt>>>;

/// Options of the skins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkinOptions {
    /// Solid layers at the bottom of every surface facing down.
    pub bottom: usize,
    /// Solid layers at the top of every surface facing up.
    pub top: usize,
    /// Line width, mm: the spacing of the lines, and half of it the inset
    /// of the lines' ends from the inner area's edge.
    pub line_width: f64,
    /// Direction of the lines on even layers, degrees from the X axis; odd
    /// layers turn 90 degrees. 0 by default: on a box, lines across an
    /// edge or along it leave no gap beside the shell, while lines meeting
    /// an edge at 45 degrees leave a small triangle between every second
    /// pair of line ends (measured in the tests).
    pub angle: f64,
}

/// One layer's skin.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LayerSkin {
    /// The whole inner area is skin (the layer gets no cell walls).
    pub full: bool,
    /// The skin region (empty when the layer has none).
    pub region: Shapes,
    /// Polylines to extrude once each at full volume, in print order.
    pub lines: Vec<Vec<Pt>>,
}

impl LayerSkin {
    /// Does the layer have skin?
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }
}

fn contours(sec: &Section) -> Vec<Vec<Pt>> {
    sec.rings.iter().map(|r| r.pts.clone()).collect()
}

fn flat(s: &Shapes) -> Vec<Vec<Pt>> {
    s.iter().flatten().cloned().collect()
}

fn ring_area(c: &[Pt]) -> f64 {
    let n = c.len();
    (0..n)
        .map(|i| {
            let (a, b) = (c[i], c[(i + 1) % n]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum::<f64>()
        / 2.0
}

/// Area of shapes (outer contours positive, holes negative, whatever
/// their orientation).
pub fn area(s: &Shapes) -> f64 {
    s.iter()
        .map(|shape| {
            shape
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    let a = ring_area(c).abs();
                    if k == 0 {
                        a
                    } else {
                        -a
                    }
                })
                .sum::<f64>()
        })
        .sum()
}

/// Is `p` inside `s` (even-odd over every contour)?
pub fn inside(s: &Shapes, p: Pt) -> bool {
    let mut odd = false;
    for c in s.iter().flatten() {
        let n = c.len();
        for i in 0..n {
            let (a, b) = (c[i], c[(i + 1) % n]);
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                if x > p[0] {
                    odd = !odd;
                }
            }
        }
    }
    odd
}

fn inset(c: &[Vec<Pt>], d: f64) -> Shapes {
    if c.is_empty() {
        return Vec::new();
    }
    if d == 0.0 {
        return c.overlay(
            &Vec::<Vec<Pt>>::new(),
            OverlayRule::Subject,
            FillRule::NonZero,
        );
    }
    c.to_vec().outline_as::<i64>(&OutlineStyle::new(-d))
}

/// The skin of every layer of `sections` (in order, bottom first; empty
/// sections are layers outside the part). `shells` shells `spacing` apart
/// bound the inner area: the sections' own innermost shell when
/// [`crate::solid::add_shells`] made them, or the same offset made here.
pub fn skins(
    sections: &[Section],
    shells: usize,
    spacing: f64,
    opts: &SkinOptions,
) -> Vec<LayerSkin> {
    let n = sections.len();
    let areas: Vec<Vec<Vec<Pt>>> = sections.iter().map(contours).collect();
    let w = opts.line_width;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        if areas[i].is_empty() || (opts.top == 0 && opts.bottom == 0) {
            out.push(LayerSkin::default());
            continue;
        }
        // the innermost shell, as add_shells made it (or made here)
        let made: Vec<Vec<Pt>> = sections[i]
            .shells
            .iter()
            .filter(|r| crate::solid::shell_number(r) == Some(shells))
            .map(|r| r.pts.clone())
            .collect();
        let inner = if shells == 0 || made.is_empty() {
            inset(&areas[i], shells as f64 * spacing)
        } else {
            made.overlay(
                &Vec::<Vec<Pt>>::new(),
                OverlayRule::Subject,
                FillRule::NonZero,
            )
        };
        let inner_area = area(&inner);
        if inner_area <= 0.0 {
            out.push(LayerSkin::default());
            continue;
        }
        // the area every layer around covers (None: a layer outside the part)
        let lo = i.checked_sub(opts.bottom);
        let hi = i + opts.top;
        let mut covered: Option<Vec<Vec<Pt>>> = None;
        let mut outside = lo.is_none() || hi >= n;
        if !outside {
            let first = lo.unwrap_or(0);
            for (j, aj) in areas.iter().enumerate().take(hi + 1).skip(first) {
                if j == i {
                    continue;
                }
                if aj.is_empty() {
                    outside = true;
                    break;
                }
                covered = Some(match covered {
                    None => aj.clone(),
                    // (a prism's sections are all the same: nothing to cut)
                    Some(c) if c == *aj => c,
                    Some(c) => flat(&c.overlay(aj, OverlayRule::Intersect, FillRule::NonZero)),
                });
            }
        }
        let region: Shapes = match (&covered, outside) {
            (_, true) | (None, _) => inner.clone(),
            (Some(c), false) if *c == areas[i] => Vec::new(),
            (Some(c), false) => flat(&inner).overlay(c, OverlayRule::Difference, FillRule::NonZero),
        };
        let region_area = area(&region);
        if region_area <= 1e-9 {
            out.push(LayerSkin::default());
            continue;
        }
        let full = region_area >= inner_area * (1.0 - 1e-6);
        // line ends half a line width inside the region; a region thinner
        // than a line gets none
        let fill = inset(&flat(&region), w / 2.0);
        let angle = (opts.angle + if i % 2 == 0 { 0.0 } else { 90.0 }).to_radians();
        let lines = fill_lines(&fill, angle, w);
        if lines.is_empty() {
            out.push(LayerSkin::default());
            continue;
        }
        out.push(LayerSkin {
            full,
            region,
            lines,
        });
    }
    out
}

/// Removes from `g` the cell walls inside the skin `region` (both ends and
/// three points between inside it), the walls this leaves hanging, and the
/// nodes left without an edge:
/// the skin lines fill that area instead. The cell cycles no longer
/// describe the graph then and are dropped.
pub fn trim_walls(g: &mut LayerGraph, region: &Shapes) {
    let before = g.edges.len();
    let nodes = &g.nodes;
    g.edges.retain(|e| {
        if !matches!(e.kind, EdgeKind::Cell { .. }) {
            return true;
        }
        let (a, b) = (nodes[e.a as usize].1, nodes[e.b as usize].1);
        let at = |t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        ![0.0, 0.25, 0.5, 0.75, 1.0]
            .iter()
            .all(|&t| inside(region, at(t)))
    });
    if g.edges.len() == before {
        return;
    }
    // walls left hanging (a node of degree 1) would force a U-turn: drop
    // them too, back to a node where walls meet
    loop {
        let mut degree = vec![0u32; g.nodes.len()];
        for e in &g.edges {
            degree[e.a as usize] += 1;
            degree[e.b as usize] += 1;
        }
        let n = g.edges.len();
        g.edges.retain(|e| {
            !matches!(e.kind, EdgeKind::Cell { .. })
                || (degree[e.a as usize] > 1 && degree[e.b as usize] > 1)
        });
        if g.edges.len() == n {
            break;
        }
    }
    let mut keep = vec![false; g.nodes.len()];
    for e in &g.edges {
        keep[e.a as usize] = true;
        keep[e.b as usize] = true;
    }
    let mut new_index = vec![u32::MAX; g.nodes.len()];
    let mut nodes = Vec::with_capacity(g.nodes.len());
    for (i, n) in g.nodes.iter().enumerate() {
        if keep[i] {
            new_index[i] = nodes.len() as u32;
            nodes.push(*n);
        }
    }
    g.nodes = nodes;
    for e in &mut g.edges {
        e.a = new_index[e.a as usize];
        e.b = new_index[e.b as usize];
    }
    g.cells.clear();
}

/// Is `p` inside `s` or within `eps` of one of its `edges`? (A join that
/// runs along the region's edge is inside it.)
fn inside_or_on(s: &Shapes, edges: &[(Pt, Pt)], p: Pt, eps: f64) -> bool {
    inside(s, p) || edges.iter().any(|&(a, b)| seg_dist(p, a, b) <= eps)
}

/// Distance from `p` to the segment `a-b`.
pub fn seg_dist(p: Pt, a: Pt, b: Pt) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 == 0.0 {
        0.0
    } else {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

fn rot(p: Pt, c: f64, s: f64) -> Pt {
    [p[0] * c - p[1] * s, p[0] * s + p[1] * c]
}

/// Does segment `a-b` cross an edge of `edges` properly (touching at an end
/// does not count)?
fn crosses_any(a: Pt, b: Pt, edges: &[(Pt, Pt)]) -> bool {
    let orient =
        |p: Pt, q: Pt, r: Pt| (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
    let eps = 1e-9;
    edges.iter().any(|&(p, q)| {
        let d1 = orient(p, q, a);
        let d2 = orient(p, q, b);
        let d3 = orient(a, b, p);
        let d4 = orient(a, b, q);
        ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps))
            && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps))
    })
}

/// Parallel lines at most `w` apart at `angle` (radians from the X axis)
/// filling `region`, joined into zig-zags: from the end of a line to the nearer end
/// of a line on the next scan line when the join is at most `3 w` long and
/// inside the region; the chains are taken nearest first.
pub fn fill_lines(region: &Shapes, angle: f64, w: f64) -> Vec<Vec<Pt>> {
    if region.is_empty() || w.is_nan() || w <= 0.0 {
        return Vec::new();
    }
    let (c, s) = (angle.cos(), angle.sin());
    // into the frame where the lines are horizontal (rotate by -angle)
    let rshapes: Shapes = region
        .iter()
        .map(|sh| {
            sh.iter()
                .map(|ct| ct.iter().map(|&p| rot(p, c, -s)).collect())
                .collect()
        })
        .collect();
    let mut edges: Vec<(Pt, Pt)> = Vec::new();
    let (mut ymin, mut ymax) = (f64::INFINITY, f64::NEG_INFINITY);
    for ct in rshapes.iter().flatten() {
        for i in 0..ct.len() {
            let (a, b) = (ct[i], ct[(i + 1) % ct.len()]);
            edges.push((a, b));
            ymin = ymin.min(a[1]);
            ymax = ymax.max(a[1]);
        }
    }
    if edges.is_empty() {
        return Vec::new();
    }
    // segments per scan line: (scan line, x0, x1). The lines span the
    // region's extent across them exactly, the first and the last on its
    // edge, at most `w` apart (as slicers adjust solid infill's spacing):
    // a fixed grid would leave up to a line width uncovered beside an edge
    // parallel to the lines.
    let eps = 1e-6 * w;
    let span = (ymax - ymin - 2.0 * eps).max(0.0);
    let m = (span / w).ceil().max(1.0) as i64;
    let step = span / m as f64;
    let y_of = move |k: i64| ymin + eps + k as f64 * step;
    let mut segs: Vec<(i64, f64, f64)> = Vec::new();
    for k in 0..=m {
        let y = y_of(k);
        let mut xs: Vec<f64> = edges
            .iter()
            .filter(|(a, b)| (a[1] > y) != (b[1] > y))
            .map(|(a, b)| a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]))
            .collect();
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            if pair[1] - pair[0] > 1e-3 {
                segs.push((k, pair[0], pair[1]));
            }
        }
    }
    let pt = |k: i64, x: f64| [x, y_of(k)];
    let mut used = vec![false; segs.len()];
    // segments of each scan line, for the joins
    let mut by_line: std::collections::BTreeMap<i64, Vec<usize>> = Default::default();
    for (i, sg) in segs.iter().enumerate() {
        by_line.entry(sg.0).or_default().push(i);
    }
    let mut chains: Vec<Vec<Pt>> = Vec::new();
    let mut at: Option<Pt> = None;
    let mut left = segs.len();
    while left > 0 {
        // the nearest free end
        let mut best: Option<(f64, usize, bool)> = None;
        for (i, sg) in segs.iter().enumerate() {
            if used[i] {
                continue;
            }
            for (rev, x) in [(false, sg.1), (true, sg.2)] {
                let d = at.map_or(0.0, |p| {
                    let q = pt(sg.0, x);
                    (p[0] - q[0]).hypot(p[1] - q[1])
                });
                if best.is_none_or(|b| d < b.0) {
                    best = Some((d, i, rev));
                }
            }
            if at.is_none() {
                break;
            }
        }
        let Some((_, mut i, mut rev)) = best else {
            break;
        };
        let mut chain: Vec<Pt> = Vec::new();
        let mut dir: Option<i64> = None;
        loop {
            used[i] = true;
            left -= 1;
            let (k, x0, x1) = segs[i];
            let (from, to) = if rev { (x1, x0) } else { (x0, x1) };
            chain.push(pt(k, from));
            chain.push(pt(k, to));
            let end = pt(k, to);
            // a join to the next scan line, on the same side
            let mut next: Option<(f64, usize)> = None;
            let dirs: &[i64] = match dir {
                Some(1) => &[1],
                Some(_) => &[-1],
                None => &[1, -1],
            };
            for &d in dirs {
                for &j in by_line.get(&(k + d)).map(|v| v.as_slice()).unwrap_or(&[]) {
                    if used[j] {
                        continue;
                    }
                    let (_, y0, y1) = segs[j];
                    // keep the zig-zag: leave at the side we arrived
                    let x = if rev { y0 } else { y1 };
                    let q = pt(k + d, x);
                    let len = (end[0] - q[0]).hypot(end[1] - q[1]);
                    if len <= 3.0 * w
                        && next.is_none_or(|b| len < b.0)
                        && !crosses_any(end, q, &edges)
                        && inside_or_on(
                            &rshapes,
                            &edges,
                            [(end[0] + q[0]) / 2.0, (end[1] + q[1]) / 2.0],
                            eps,
                        )
                    {
                        next = Some((len, j));
                    }
                }
                if next.is_some() {
                    dir = Some(d);
                    break;
                }
            }
            match next {
                Some((_, j)) => {
                    i = j;
                    rev = !rev;
                }
                None => break,
            }
        }
        // consecutive points: the join ends where the next line starts
        chain.dedup();
        at = chain.last().copied();
        chains.push(chain.into_iter().map(|p| rot(p, c, s)).collect());
    }
    chains
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solid::Solid;

    /// The farthest sampled point of the inner area (inside the 2nd shell,
    /// 1 mm in) of the 10 mm cube's layer `i` from a skin line or that shell.
    fn worst_gap(sk: &LayerSkin) -> f64 {
        let mut worst: f64 = 0.0;
        for a in 0..=160 {
            for b in 0..=160 {
                let p = [1.0 + 8.0 * a as f64 / 160.0, 1.0 + 8.0 * b as f64 / 160.0];
                let shell = (p[0] - 1.0).min(9.0 - p[0]).min(p[1] - 1.0).min(9.0 - p[1]);
                let d = sk
                    .lines
                    .iter()
                    .flat_map(|l| l.windows(2).map(|s| seg_dist(p, s[0], s[1])))
                    .fold(shell, f64::min);
                worst = worst.max(d);
            }
        }
        worst
    }

    #[test]
    fn cube_skins_are_the_first_and_last_layers_and_cover_them() {
        let cube = Solid::cube(10.0);
        let zs: Vec<f64> = (0..20).map(|k| (k as f64 + 0.5) * 0.5).collect();
        let secs = cube.sections(&zs);
        let mut opts = SkinOptions {
            bottom: 3,
            top: 3,
            line_width: 0.45,
            angle: 0.0,
        };
        let sk = skins(&secs, 2, 0.5, &opts);
        let with: Vec<usize> = (0..20).filter(|&i| !sk[i].is_empty()).collect();
        assert_eq!(with, vec![0, 1, 2, 17, 18, 19]);
        assert!(with.iter().all(|&i| sk[i].full));
        // every point of the inner area is within half a line width of a
        // line or of the shell
        for &i in &[0usize, 1, 19] {
            let g = worst_gap(&sk[i]);
            assert!(g <= 0.225 + 1e-9, "layer {i}: {g}");
        }
        // 0 degrees on even layers, 90 on odd ones; one zig-zag for a square
        assert_eq!(sk[0].lines.len(), 1);
        let l = &sk[0].lines[0];
        assert!((l[0][1] - l[1][1]).abs() < 1e-9 && (l[0][0] - l[1][0]).abs() > 7.0);
        let l = &sk[1].lines[0];
        assert!((l[0][0] - l[1][0]).abs() < 1e-9 && (l[0][1] - l[1][1]).abs() > 7.0);
        // at 45 degrees, the line ends leave triangles beside the shell
        // beyond half a line width (0.300 mm from any line here)
        opts.angle = 45.0;
        let sk = skins(&secs, 2, 0.5, &opts);
        let g = worst_gap(&sk[0]);
        assert!(g > 0.225 && g < 0.31, "{g}");
        let l = &sk[0].lines[0];
        assert!(((l[1][1] - l[0][1]) / (l[1][0] - l[0][0]) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn no_skin_without_top_and_bottom_and_holes_stay_empty() {
        let secs = Solid::holed_block().sections(&[0.05, 0.15, 0.25]);
        let none = SkinOptions {
            bottom: 0,
            top: 0,
            line_width: 0.45,
            angle: 0.0,
        };
        assert!(skins(&secs, 2, 0.5, &none).iter().all(|s| s.is_empty()));
        let opts = SkinOptions {
            bottom: 2,
            top: 1,
            line_width: 0.45,
            angle: 0.0,
        };
        let sk = skins(&secs, 0, 0.5, &opts);
        assert!(sk.iter().all(|s| s.full));
        // the hole (radius 10 round the centre 32.5, 20) gets no line
        for l in &sk[0].lines {
            for s in l.windows(2) {
                assert!(seg_dist([32.5, 20.0], s[0], s[1]) > 10.0, "{s:?}");
            }
        }
    }

    #[test]
    fn overhang_gets_bottom_skin_only_over_the_air() {
        // a 10 x 10 block whose upper half is 20 x 10: the overhang
        let zs = [0.5, 1.5, 2.5, 3.5, 4.5, 5.5];
        let sq = |x1: f64| crate::solid::Section {
            z: 0.0,
            rings: vec![crate::solid::Ring {
                pts: vec![[0.0, 0.0], [x1, 0.0], [x1, 10.0], [0.0, 10.0]],
                vertex_ids: vec![0, 1, 2, 3],
                edge_ids: vec![0, 1, 2, 3],
            }],
            open_chains: 0,
            open_pieces: Vec::new(),
            gaps_closed: 0,
            widest_gap: 0.0,
            slivers: 0,
            shells: Vec::new(),
        };
        let secs: Vec<_> = zs
            .iter()
            .map(|&z| sq(if z < 3.0 { 10.0 } else { 20.0 }))
            .collect();
        let opts = SkinOptions {
            bottom: 1,
            top: 1,
            line_width: 0.45,
            angle: 0.0,
        };
        let sk = skins(&secs, 0, 0.5, &opts);
        // layer 3 is over the overhang: skin only on x > 10
        assert!(!sk[3].full && !sk[3].is_empty());
        assert!(
            (area(&sk[3].region) - 100.0).abs() < 1e-6,
            "{}",
            area(&sk[3].region)
        );
        assert!(sk[3].lines.iter().flatten().all(|p| p[0] > 10.0));
        // layer 2 is under the wider layer 3: covered, no skin
        assert!(sk[2].is_empty() && sk[1].is_empty() && sk[4].is_empty());
        assert!(sk[0].full && sk[5].full);
    }
}
