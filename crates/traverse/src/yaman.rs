//! The algorithm of Yaman et al. (thesis 4.1.3, Algorithm 11): walk the
//! cells' boundaries, each edge once per side, choosing the cell to
//! continue in by three rules. With `last` the edge just traversed, its
//! cell C and the cell N on its other side (the "neighbour cell"):
//!
//! 1. if N is not marked yet (none of its edges traversed), continue in N
//!    (its edge at the current node is `last` backwards: a U-turn);
//! 2. else if C still has an edge at the current node, stay in C;
//! 3. else continue in another cell with an edge at the current node,
//!    preferring one that is not N.
//!
//! Cells are the faces of the drawing, boundary included (the `faces` module (src/faces.rs));
//! each face edge is one copy of the doubled edge, so every edge is
//! traversed once in each direction. Choices where the text is ambiguous:
//! the pseudocode tests "an edge into another cell" before "unchanged",
//! the prose says the current cell is kept when it has an edge at the node
//! (rule 2): the prose is followed. The first edge is the first
//! counter-clockwise at the start node. The thesis says the rules always
//! give an Euler cycle; when they return to the start with edges left, the
//! rest is spliced in Hierholzer-style (stack order), continuing the rules
//! from the splice node, so there is never a fast travel inside a
//! component.
//!
//! ```
//! use gcz_traverse::{generate, metrics, validate, yaman::Yaman, Traversal};
//! let g = generate::grid(3);
//! let w = Yaman.plan(&g, None).unwrap();
//! validate(&g, &w).unwrap();
//! assert_eq!(metrics(&g, &w).fast_travels, 0);
//! ```

use crate::components::plan_by_component;
use crate::faces::faces;
use crate::graph::{Graph, NIL};
use crate::{Error, Planned, Point, Traversal};

/// Algorithm 11. Stateless.
#[derive(Clone, Copy, Debug, Default)]
pub struct Yaman;

impl Traversal for Yaman {
    fn name(&self) -> &'static str {
        "yaman"
    }
    fn plan_report(&self, g: &Graph, start: Option<Point>) -> Result<Planned, Error> {
        let fs = faces(g);
        let mut used = vec![false; g.adj.len()];
        let mut marked = vec![false; fs.len()];
        let walk = plan_by_component(g, start, |s| {
            // stack of (node, arriving dart)
            let mut stack: Vec<(u32, u32)> = vec![(s, NIL)];
            let mut out = Vec::new();
            while let Some(&(v, arr)) = stack.last() {
                let range = g.adj_start[v as usize]..g.adj_start[v as usize + 1];
                let free = |k: &u32| !used[*k as usize];
                let pick = if arr == NIL {
                    range.clone().find(free)
                } else {
                    let c = fs.dart_face[arr as usize];
                    let n = fs.dart_face[g.twin[arr as usize] as usize];
                    let in_face = |f: u32| {
                        range
                            .clone()
                            .filter(free)
                            .find(|&k| fs.dart_face[k as usize] == f)
                    };
                    if !marked[n as usize] {
                        in_face(n)
                    } else {
                        None
                    }
                    .or_else(|| in_face(c))
                    .or_else(|| {
                        range
                            .clone()
                            .filter(free)
                            .find(|&k| fs.dart_face[k as usize] != n)
                    })
                    .or_else(|| range.clone().find(free))
                };
                match pick {
                    Some(k) => {
                        used[k as usize] = true;
                        marked[fs.dart_face[k as usize] as usize] = true;
                        stack.push((g.adj[k as usize].0, k));
                    }
                    None => {
                        out.push(v);
                        stack.pop();
                    }
                }
            }
            out.reverse();
            Ok(vec![out])
        })?;
        Ok(Planned::without_fallback(g, walk))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_graphs::two_squares;
    use crate::{metrics, validate, Walk};

    /// Traced by hand (cells: A = 0-1-4-3, B = 1-2-5-4, boundary O =
    /// 0-3-4-5-2-1 clockwise): 0-1 in A; N = O unmarked, so rule 1 turns
    /// back 1-0 into O; O is kept (rule 2) along 0-3-4-5; at 5, N = B is
    /// unmarked: 5-4 (rule 1); B is kept: 4-1-2-5; B has no edge left at 5
    /// and N = O is the only cell there: 5-2 (rule 3); O kept: 2-1; O has
    /// none left at 1: A, not the neighbour B (rule 3): 1-4-3-0.
    #[test]
    fn rules_on_two_squares() {
        let g = two_squares();
        let w = Yaman.plan(&g, None).unwrap();
        assert_eq!(
            w,
            Walk::from_segments([vec![0, 1, 0, 3, 4, 5, 4, 1, 2, 5, 2, 1, 4, 3, 0]])
        );
        validate(&g, &w).unwrap();
        assert_eq!(metrics(&g, &w).u_turns, 3);
    }
}
