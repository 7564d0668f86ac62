//! The naive algorithm (thesis 4.1.1, Algorithm 9): traverse the cells one
//! after the other, each all the way round, with a fast travel whenever the
//! next cell does not start where the last one ended.
//!
//! The cells are the faces of the drawing, the boundary included (see
//! the `faces` module (src/faces.rs)); tracing every face once covers every edge exactly
//! twice. Within a component the cells come in the order they are found
//! (scanning nodes in input order, neighbours counter-clockwise), except
//! that the first is a cell at the start node, begun there; each cell
//! starts at its first node. Components are visited nearest-first.
//!
//! ```
//! use gcz_traverse::{generate, metrics, naive::Naive, validate, Traversal};
//! let g = generate::grid(3);
//! let w = Naive.plan(&g, None).unwrap();
//! validate(&g, &w).unwrap();
//! assert!(metrics(&g, &w).fast_travels > 0);
//! ```

use crate::components::plan_by_component;
use crate::faces::faces;
use crate::graph::Graph;
use crate::{Error, Planned, Point, Traversal};

/// Algorithm 9. Stateless.
#[derive(Clone, Copy, Debug, Default)]
pub struct Naive;

impl Traversal for Naive {
    fn name(&self) -> &'static str {
        "naive"
    }
    fn plan_report(&self, g: &Graph, start: Option<Point>) -> Result<Planned, Error> {
        let fs = faces(g);
        let (comp, ncomp) = g.components();
        let mut by_comp: Vec<Vec<u32>> = vec![Vec::new(); ncomp];
        for f in 0..fs.len() as u32 {
            let d0 = fs.darts(f)[0];
            let c = comp[fs.dart_src[d0 as usize] as usize];
            by_comp[c as usize].push(f);
        }
        let walk = plan_by_component(g, start, |s| {
            let c = comp[s as usize] as usize;
            let first_dart = g.adj_start[s as usize];
            let first_face = fs.dart_face[first_dart as usize];
            let mut segs: Vec<Vec<u32>> = Vec::new();
            // the first cell, begun at s
            let darts = fs.darts(first_face);
            let i = darts.iter().position(|&k| k == first_dart).unwrap_or(0);
            let mut seg: Vec<u32> = darts[i..]
                .iter()
                .chain(darts[..i].iter())
                .map(|&k| fs.dart_src[k as usize])
                .collect();
            seg.push(s);
            for &f in &by_comp[c] {
                if f == first_face {
                    continue;
                }
                let nodes: Vec<u32> = fs.nodes(f).collect();
                if seg.last() == nodes.first() {
                    seg.extend_from_slice(&nodes[1..]);
                } else {
                    segs.push(std::mem::replace(&mut seg, nodes));
                }
            }
            segs.push(seg);
            Ok(segs)
        })?;
        Ok(Planned::without_fallback(g, walk))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_graphs::two_squares;
    use crate::{metrics, validate, Walk};

    /// By hand: the cells are found as A (from dart 0-1), the boundary (from
    /// 0-3) and B (from 1-2); A and the boundary both start at 0, B at 1.
    #[test]
    fn cells_one_after_the_other() {
        let g = two_squares();
        let w = Naive.plan(&g, None).unwrap();
        let want =
            Walk::from_segments([vec![0, 1, 4, 3, 0, 3, 4, 5, 2, 1, 0], vec![1, 2, 5, 4, 1]]);
        assert_eq!(w, want);
        validate(&g, &w).unwrap();
        let m = metrics(&g, &w);
        assert_eq!((m.fast_travels, m.u_turns), (1, 1));
        assert!((m.travel_length - 1.0).abs() < 1e-12);
    }
}
