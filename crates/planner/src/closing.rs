//! Closing the gaps of a mesh's outline: open pieces of one section (a
//! mesh that is not a closed surface: missing triangles, cracks between
//! vertices that should be one) are joined end to start across gaps up to
//! a closing radius, as slicers do, before the pieces that still do not
//! close are dropped.
//!
//! The rule (PrusaSlicer's `chain_open_polylines_close_gaps` in
//! `TriangleMeshSlicer.cpp` works the same way, with a fixed 2 mm): the
//! pieces are taken longest first; a piece's end is joined to the nearest
//! start of another open piece within the radius, again and again, until
//! its own start is the nearest start within the radius, when the piece is
//! closed into a ring. A piece whose own start is nearest but whose gap is
//! at least 0.3 of its length (a short piece folding back on itself) looks
//! for another piece first. Pieces keep their direction (the slicing
//! orients every piece with the solid on its left, missing triangles or
//! not), so no piece is reversed.
//!
//! The new edge across a gap gets source id [`GAP_TAG`] | the mesh edge
//! at the gap's start, so the gap's edge keeps its identity from layer to
//! layer while the same triangle is missing.

use crate::geom::{dist, Pt};
use crate::solid::Ring;

/// Source-id space of the edges that close a gap (bit 63: never a face
/// id, a shell id or a mesh-edge key of a mesh under 2^31 vertices).
pub const GAP_TAG: u64 = 1 << 63;

/// The default closing radius, mm: PrusaSlicer's gap for joining open
/// outline pieces (`max_gap = 2.` in `TriangleMeshSlicer.cpp`,
/// `make_loops`). Its 0.049 mm `slice_closing_radius` is another step (a
/// morphological closing of the finished outline), too small for a missing
/// triangle: the corpus bunny's triangles are about 1 mm across.
pub const DEFAULT_CLOSING_RADIUS_MM: f64 = 2.0;

/// The closing radii accepted, mm (0 closes nothing).
pub const CLOSING_RADIUS_RANGE_MM: (f64, f64) = (0.0, 5.0);

/// An open piece of outline: `pts[k]` has source id `vertex_ids[k]`, the
/// edge `pts[k] -> pts[k + 1]` source id `edge_ids[k]` (one fewer edges
/// than points).
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    pub pts: Vec<Pt>,
    pub vertex_ids: Vec<u64>,
    pub edge_ids: Vec<u64>,
}

impl Piece {
    fn length(&self) -> f64 {
        self.pts.windows(2).map(|w| dist(w[0], w[1])).sum()
    }
}

/// A piece that did not close: where it runs, and the gap it would need.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct OpenPiece {
    pub start: Pt,
    pub end: Pt,
    /// Distance from its end to the nearest start of an open piece (its
    /// own included): the closing radius that would join it there.
    pub gap: f64,
}

/// What [`close_gaps`] did to one section.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Closed {
    pub rings: Vec<Ring>,
    /// Pieces left open (dropped by the caller).
    pub open: Vec<OpenPiece>,
    /// Gaps closed, and the widest of them (mm).
    pub gaps: usize,
    pub widest: f64,
    /// Pieces left over that are no longer than the radius, dropped
    /// without a warning: what they enclose is no wider than the gaps
    /// being closed (a crack leaves such slivers where a chain joined a
    /// nearer start across them).
    pub slivers: usize,
}

/// Joins `pieces` across gaps up to `radius` (see the module doc). Rings
/// of fewer than 3 points are dropped as open.
pub fn close_gaps(pieces: Vec<Piece>, radius: f64) -> Closed {
    let mut out = Closed::default();
    let radius = if radius.is_finite() {
        radius.max(0.0)
    } else {
        0.0
    };
    let mut order: Vec<usize> = (0..pieces.len()).collect();
    let lengths: Vec<f64> = pieces.iter().map(Piece::length).collect();
    // longest first; ties by the first source id, so the result does not
    // depend on the order the pieces were found in
    order.sort_by(|&a, &b| {
        lengths[b]
            .total_cmp(&lengths[a])
            .then(pieces[a].vertex_ids[0].cmp(&pieces[b].vertex_ids[0]))
    });
    // starts sorted by x, for a window search
    let mut by_x: Vec<usize> = (0..pieces.len()).collect();
    by_x.sort_by(|&a, &b| pieces[a].pts[0][0].total_cmp(&pieces[b].pts[0][0]));
    let xs: Vec<f64> = by_x.iter().map(|&i| pieces[i].pts[0][0]).collect();
    let mut consumed = vec![false; pieces.len()];
    // the nearest unconsumed start to `p` (not `skip`) within `r`
    let nearest = |p: Pt, r: f64, skip: usize, consumed: &[bool]| -> Option<(usize, f64)> {
        let lo = xs.partition_point(|&x| x < p[0] - r);
        let mut best: Option<(usize, f64)> = None;
        for &i in &by_x[lo..] {
            let s = pieces[i].pts[0];
            if s[0] > p[0] + r {
                break;
            }
            if i == skip || consumed[i] {
                continue;
            }
            let d = dist(p, s);
            if d <= r && best.is_none_or(|(_, bd)| d < bd) {
                best = Some((i, d));
            }
        }
        best
    };
    let mut gap_ids = std::collections::HashSet::new();
    let mut extra = 0u64;
    let mut gap_id = |after: u64| -> u64 {
        let id = GAP_TAG | (after & !GAP_TAG);
        if gap_ids.insert(id) {
            id
        } else {
            extra += 1;
            GAP_TAG | (1 << 62) | extra
        }
    };
    let mut left_open: Vec<usize> = Vec::new();
    for &first in &order {
        if consumed[first] {
            continue;
        }
        consumed[first] = true;
        let mut cur = pieces[first].clone();
        let mut len = lengths[first];
        let mut gaps = Vec::new();
        loop {
            let end = *cur.pts.last().expect("a piece has points");
            let own = dist(end, cur.pts[0]);
            let other = nearest(end, radius, first, &consumed);
            let close = own <= radius
                && match other {
                    None => true,
                    Some((_, d)) => own <= d && own < 0.3 * len,
                };
            if close {
                let last = *cur.vertex_ids.last().expect("ids");
                if own == 0.0 {
                    // the end is the start: drop the repeated point
                    cur.pts.pop();
                    cur.vertex_ids.pop();
                } else {
                    cur.edge_ids.push(gap_id(last));
                    gaps.push(own);
                }
                if cur.pts.len() >= 3 && cur.edge_ids.len() == cur.pts.len() {
                    out.gaps += gaps.len();
                    for g in gaps {
                        out.widest = out.widest.max(g);
                    }
                    out.rings.push(Ring {
                        pts: cur.pts,
                        vertex_ids: cur.vertex_ids,
                        edge_ids: cur.edge_ids,
                    });
                } else {
                    left_open.push(first);
                }
                break;
            }
            let Some((next, d)) = other else {
                left_open.push(first);
                break;
            };
            consumed[next] = true;
            let q = &pieces[next];
            len += d + lengths[next];
            let last = *cur.vertex_ids.last().expect("ids");
            if d == 0.0 {
                // the same point: one vertex, the first piece's
                cur.pts.extend_from_slice(&q.pts[1..]);
                cur.vertex_ids.extend_from_slice(&q.vertex_ids[1..]);
            } else {
                cur.edge_ids.push(gap_id(last));
                gaps.push(d);
                cur.pts.extend_from_slice(&q.pts);
                cur.vertex_ids.extend_from_slice(&q.vertex_ids);
            }
            cur.edge_ids.extend_from_slice(&q.edge_ids);
        }
    }
    // What is left open is reported by the original pieces (a failed
    // join's pieces are all left out): where each runs, and the gap that
    // would have closed it.
    let mut dropped = vec![false; pieces.len()];
    for &i in &left_open {
        dropped[i] = true;
    }
    let in_rings: std::collections::HashSet<u64> = out
        .rings
        .iter()
        .flat_map(|r| r.vertex_ids.iter().copied())
        .collect();
    for (i, p) in pieces.iter().enumerate() {
        if dropped[i] || !in_rings.contains(&p.vertex_ids[0]) {
            if lengths[i] <= radius && radius > 0.0 {
                out.slivers += 1;
                continue;
            }
            let end = *p.pts.last().expect("points");
            let gap = pieces
                .iter()
                .map(|q| dist(end, q.pts[0]))
                .fold(f64::INFINITY, f64::min);
            out.open.push(OpenPiece {
                start: p.pts[0],
                end,
                gap,
            });
        }
    }
    out
}

/// Layers whose section had pieces of outline that do not close (a mesh
/// that is not a closed surface, with gaps wider than its closing radius):
/// those pieces are left out of the plan.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct OpenOutline {
    /// How many layers had open pieces.
    pub layers: usize,
    /// The lowest of them (slicing height, mm)...
    pub first_z: f64,
    /// ... its number among the sliced layers (from 1, as `gcz render
    /// --layer` counts when no layer below is empty) ...
    pub first_layer: usize,
    /// ... and one of its open pieces: where it starts and ends (mm, the
    /// mesh moved to the origin) and the gap that would close it.
    pub first_piece: OpenPiece,
    /// The widest gap any open piece needs: a closing radius this large
    /// (and within [`CLOSING_RADIUS_RANGE_MM`]) would join every piece
    /// somewhere (not necessarily into rings).
    pub widest_gap: f64,
}

/// Layers whose open pieces were closed across gaps.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ClosedGaps {
    pub layers: usize,
    pub gaps: usize,
    /// The widest gap closed, mm.
    pub widest: f64,
    /// Pieces no longer than the radius dropped quietly (see
    /// [`Closed::slivers`]).
    pub slivers: usize,
    /// The lowest layer with a closed gap (slicing height, mm).
    pub first_z: f64,
}

/// What the sections of a print say about their outline's gaps: the open
/// pieces left out, and the gaps closed.
pub fn summarize(sections: &[crate::solid::Section]) -> (Option<OpenOutline>, Option<ClosedGaps>) {
    let open = sections
        .iter()
        .enumerate()
        .find(|(_, s)| s.open_chains > 0)
        .map(|(k, first)| OpenOutline {
            layers: sections.iter().filter(|s| s.open_chains > 0).count(),
            first_z: first.z,
            first_layer: k + 1,
            first_piece: first.open_pieces.first().copied().unwrap_or(OpenPiece {
                start: [f64::NAN; 2],
                end: [f64::NAN; 2],
                gap: f64::NAN,
            }),
            widest_gap: sections
                .iter()
                .flat_map(|s| s.open_pieces.iter().map(|p| p.gap))
                .fold(0.0, f64::max),
        });
    let closed = sections
        .iter()
        .find(|s| s.gaps_closed > 0 || s.slivers > 0)
        .map(|first| ClosedGaps {
            layers: sections
                .iter()
                .filter(|s| s.gaps_closed > 0 || s.slivers > 0)
                .count(),
            gaps: sections.iter().map(|s| s.gaps_closed).sum(),
            slivers: sections.iter().map(|s| s.slivers).sum(),
            widest: sections.iter().map(|s| s.widest_gap).fold(0.0, f64::max),
            first_z: first.z,
        });
    (open, closed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn piece(pts: &[Pt], first_id: u64) -> Piece {
        let n = pts.len() as u64;
        Piece {
            pts: pts.to_vec(),
            vertex_ids: (first_id..first_id + n).collect(),
            edge_ids: (first_id..first_id + n - 1).map(|k| k + 1000).collect(),
        }
    }

    /// The unit square with its edges cut into pieces and small gaps.
    #[test]
    fn a_square_in_two_pieces_closes_across_both_gaps() {
        let a = piece(&[[0.0, 0.0], [1.0, 0.0], [1.0, 0.99]], 0);
        let b = piece(&[[1.0, 1.0], [0.0, 1.0], [0.0, 0.01]], 10);
        let c = close_gaps(vec![b.clone(), a.clone()], 0.05);
        assert_eq!(c.rings.len(), 1, "{c:?}");
        assert!(c.open.is_empty());
        assert_eq!(c.gaps, 2);
        assert!((c.widest - 0.01).abs() < 1e-12);
        let r = &c.rings[0];
        assert_eq!(r.pts.len(), 6);
        assert_eq!(r.edge_ids.len(), 6);
        assert!((r.area() - 1.0).abs() < 0.02, "{}", r.area());
        // the gap edges are tagged, the others kept
        assert_eq!(r.edge_ids.iter().filter(|&&e| e & GAP_TAG != 0).count(), 2);
        // a radius below the gaps closes nothing, and says what it needed
        let c = close_gaps(vec![a, b], 0.005);
        assert!(c.rings.is_empty());
        assert_eq!(c.open.len(), 2);
        for o in &c.open {
            assert!((o.gap - 0.01).abs() < 1e-12, "{o:?}");
        }
    }

    #[test]
    fn the_nearest_start_is_joined_first() {
        // two squares side by side, each open at one corner; a radius
        // that reaches across from one to the other still joins each
        // square's own start, which is nearer
        let a = piece(
            &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.1]],
            0,
        );
        let b = piece(
            &[[1.2, 0.0], [2.2, 0.0], [2.2, 1.0], [1.2, 1.0], [1.2, 0.1]],
            10,
        );
        let c = close_gaps(vec![a, b], 2.0);
        assert_eq!(c.rings.len(), 2);
        for r in &c.rings {
            assert!((r.area() - 1.0).abs() < 1e-9, "{}", r.area());
        }
        assert_eq!(c.gaps, 2);
    }

    #[test]
    fn an_end_on_the_start_closes_without_a_new_edge() {
        let a = piece(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]], 0);
        let c = close_gaps(vec![a], 0.0);
        assert_eq!(c.rings.len(), 1);
        assert_eq!(c.gaps, 0);
        assert_eq!(c.rings[0].pts.len(), 3);
        assert_eq!(c.rings[0].edge_ids, vec![1000, 1001, 1002]);
    }

    #[test]
    fn a_lone_segment_is_no_ring() {
        let a = piece(&[[0.0, 0.0], [1.5, 0.0]], 0);
        let c = close_gaps(vec![a], 1.0);
        assert!(c.rings.is_empty());
        assert_eq!(c.open.len(), 1);
        assert_eq!(c.slivers, 0);
    }

    #[test]
    fn a_sliver_skipped_by_a_nearer_start_is_dropped_quietly() {
        // the square's first piece ends at (1, 0.5); the second starts
        // 0.01 from there, the sliver 0.02 away
        let a = piece(&[[0.0, 0.0], [1.0, 0.0], [1.0, 0.5]], 0);
        let b = piece(&[[1.0, 0.51], [1.0, 1.0], [0.0, 1.0], [0.0, 0.01]], 10);
        let sliver = piece(&[[1.0, 0.52], [1.0, 0.525]], 20);
        let c = close_gaps(vec![a, b, sliver], 0.05);
        assert_eq!(c.rings.len(), 1);
        assert!(c.open.is_empty(), "{c:?}");
        assert_eq!(c.slivers, 1);
        // without a radius it is an open piece like the others
        let c = close_gaps(vec![piece(&[[1.0, 0.52], [1.0, 0.525]], 20)], 0.0);
        assert_eq!((c.open.len(), c.slivers), (1, 0));
    }
}
