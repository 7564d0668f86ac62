//! Modified Hierholzer (thesis 3.1.2, Algorithm 2): Hierholzer's algorithm
//! that avoids U-turns while walking and while inserting subpaths.
//!
//! While walking, the next edge is never the one just arrived along when
//! another is available, and among the others an edge that has not been
//! traversed yet (both copies unused) is preferred; ties go to the first in
//! counter-clockwise order. A closed subpath is inserted at a path node
//! with unused edges "such that no U-turn occurs", and reversed if that
//! fails.
//!
//! Choices where Algorithm 2 is silent:
//! - When the only unused edge at a node is the one just arrived along
//!   (always so at a degree-1 node), it is taken: the walk must go on, the
//!   U-turn is counted.
//! - The subpath's first edge also avoids both path neighbours of the
//!   insertion node, which makes one of the two orientations always fit.
//! - The insertion node is found the stack way (the latest path node with
//!   unused edges, as in [`crate::hierholzer`]).
//! - If U-turns remain at nodes of degree >= 2 (both orientations failed),
//!   the converter fallback removes them ([`crate::converter`]); the count
//!   before the fallback is reported in [`crate::Planned`].
//!
//! O(E) plus the fallback when it runs.
//!
//! ```
//! use gcz_traverse::{generate, metrics, modified_hierholzer::ModifiedHierholzer, Traversal};
//! let g = generate::random_planar(6, 1);
//! let w = ModifiedHierholzer.plan(&g, None).unwrap();
//! assert_eq!(metrics(&g, &w).u_turns, 0);
//! ```

use crate::components::{forced_u_turns, plan_by_component};
use crate::graph::{Graph, NIL};
use crate::walk::u_turns_in;
use crate::{Error, Planned, Point, Traversal};

/// Algorithm 2 (with the converter fallback). Stateless.
#[derive(Clone, Copy, Debug, Default)]
pub struct ModifiedHierholzer;

/// Per-graph working state, reused across components.
pub(crate) struct State {
    rem: Vec<u8>,
    remdeg: Vec<u32>,
}

impl State {
    pub fn new(g: &Graph) -> State {
        State {
            rem: vec![2u8; g.edge_count()],
            remdeg: (0..g.node_count() as u32)
                .map(|v| 2 * g.deg(v) as u32)
                .collect(),
        }
    }
}

/// Chooses the next edge at `c` (arrived from `p`), avoiding `avoid` nodes
/// if possible, then preferring untraversed edges; first in adjacency order.
#[inline]
fn choose(g: &Graph, st: &State, c: u32, avoid: [u32; 2]) -> Option<(u32, u32)> {
    let mut best: Option<(u8, (u32, u32))> = None;
    for &(w, e) in g.nbrs(c) {
        let r = st.rem[e as usize];
        if r == 0 {
            continue;
        }
        let rank = (u8::from(w == avoid[0] || w == avoid[1]) << 1) | u8::from(r == 1);
        if rank == 0 {
            return Some((w, e));
        }
        if !matches!(best, Some((b, _)) if rank >= b) {
            best = Some((rank, (w, e)));
        }
    }
    best.map(|(_, x)| x)
}

/// Walks from `v` until stuck (which is back at `v`); returns the nodes
/// after `v`, ending with `v`. The first edge avoids `a` and `b`.
fn walk_closed(g: &Graph, st: &mut State, v: u32, a: u32, b: u32, out: &mut Vec<u32>) {
    out.clear();
    let mut c = v;
    let mut avoid = [a, b];
    while let Some((w, e)) = choose(g, st, c, avoid) {
        st.rem[e as usize] -= 1;
        st.remdeg[c as usize] -= 1;
        st.remdeg[w as usize] -= 1;
        out.push(w);
        avoid = [c, NIL];
        c = w;
    }
}

/// Algorithm 2 on the component of `s`: a closed walk from `s` (internal
/// indices), U-turns only where the walk was forced into one.
pub(crate) fn circuit(g: &Graph, st: &mut State, s: u32) -> Vec<u32> {
    // the path as a doubly linked list of entries
    let mut node: Vec<u32> = vec![s];
    let mut next: Vec<u32> = vec![NIL];
    let mut prev: Vec<u32> = vec![NIL];
    let mut sub = Vec::new();
    walk_closed(g, st, s, NIL, NIL, &mut sub);
    for &w in &sub {
        let i = node.len() as u32;
        node.push(w);
        prev.push(i - 1);
        next.push(NIL);
        next[i as usize - 1] = i;
    }
    let mut pending: Vec<u32> = (0..node.len() as u32).collect();
    while let Some(ent) = pending.pop() {
        let v = node[ent as usize];
        if st.remdeg[v as usize] == 0 {
            continue;
        }
        let pe = prev[ent as usize];
        let ne = next[ent as usize];
        let a = if pe == NIL { NIL } else { node[pe as usize] };
        let b = if ne == NIL { NIL } else { node[ne as usize] };
        walk_closed(g, st, v, a, b, &mut sub);
        if sub.is_empty() {
            continue;
        }
        let x1 = sub[0];
        let xk = if sub.len() >= 2 {
            sub[sub.len() - 2]
        } else {
            v
        };
        let fwd_ok = x1 != a && xk != b;
        let rev_ok = xk != a && x1 != b;
        let reverse = !fwd_ok && rev_ok;
        // insertion after `ent`: the subpath's inner nodes then a new entry for v
        let mut last = ent;
        let k = sub.len();
        for j in 0..k {
            let w = if j + 1 == k {
                v
            } else if reverse {
                sub[k - 2 - j]
            } else {
                sub[j]
            };
            let i = node.len() as u32;
            node.push(w);
            prev.push(last);
            next.push(NIL);
            next[last as usize] = i;
            last = i;
            pending.push(i);
        }
        next[last as usize] = ne;
        if ne != NIL {
            prev[ne as usize] = last;
        }
    }
    let mut out = Vec::with_capacity(node.len());
    let mut e = 0u32;
    while e != NIL {
        out.push(node[e as usize]);
        e = next[e as usize];
    }
    out
}

impl Traversal for ModifiedHierholzer {
    fn name(&self) -> &'static str {
        "modified-hierholzer"
    }
    fn plan_report(&self, g: &Graph, start: Option<Point>) -> Result<Planned, Error> {
        let mut st = State::new(g);
        let mut before = 0;
        let walk = plan_by_component(g, start, |s| {
            let c = circuit(g, &mut st, s);
            // only U-turns at nodes of degree >= 2 can be removed
            if crate::transitions::avoidable_u_turns(&c, |v| g.deg(v) == 1) == 0 {
                return Ok(vec![c]);
            }
            before += u_turns_in(&c);
            Ok(vec![crate::converter::convert_closed(g, c, s)])
        })?;
        let forced = forced_u_turns(g, &walk);
        Ok(Planned {
            walk,
            u_turns_before_fallback: before,
            forced_u_turns: forced,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_graphs::{grid, random_planar};
    use crate::{metrics, validate};

    #[test]
    fn grids_and_planar_graphs_have_no_u_turns() {
        for g in [
            grid(1),
            grid(2),
            grid(7),
            random_planar(9, 4),
            random_planar(5, 11),
        ] {
            let p = ModifiedHierholzer.plan_report(&g, None).unwrap();
            validate(&g, &p.walk).unwrap();
            let m = metrics(&g, &p.walk);
            assert_eq!(m.u_turns, 0);
            assert_eq!(m.fast_travels, 0);
        }
    }

    #[test]
    fn starts_at_the_nearest_node() {
        let g = grid(4);
        let w = ModifiedHierholzer
            .plan(&g, Some(Point::new(3.1, 2.2)))
            .unwrap();
        assert_eq!(w.first(), Some(crate::generate::grid_id(4, 2, 3)));
        assert_eq!(w.last(), w.first());
    }
}
