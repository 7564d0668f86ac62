//! Hierholzer's algorithm on the doubled graph (thesis 3.1.1, Algorithm 1).
//!
//! Walk from the start node along unused edge copies until stuck (which, all
//! degrees being even, happens only back at the start); then take a node of
//! the path that still has unused copies, walk a closed subpath from it and
//! insert it into the path there; repeat until every copy is used. No fast
//! travel is needed, but U-turns are not considered.
//!
//! Ambiguity resolved: Algorithm 1 says "for each node in Path", which
//! would pick the first such node from the start; the thesis's Figure 3.1
//! instead inserts the subpath 3-4-7-4-3 at node 3 although node 4, earlier
//! in the path, also had unused edges. That is the classical stack form of
//! the algorithm (backtrack from the end of the path to the last node with
//! unused edges), which is also what makes it O(E); it is what this module
//! implements. At a node the next edge is the first unused one in
//! counter-clockwise order from the +x axis.
//!
//! ```
//! use gcz_traverse::{generate, hierholzer::Hierholzer, metrics, validate, Traversal};
//! let g = generate::grid(2);
//! let w = Hierholzer.plan(&g, None).unwrap();
//! validate(&g, &w).unwrap();
//! assert_eq!(metrics(&g, &w).fast_travels, 0);
//! ```

use crate::components::plan_by_component;
use crate::graph::Graph;
use crate::{Error, Planned, Point, Traversal};

/// Algorithm 1. Stateless; see the module docs.
#[derive(Clone, Copy, Debug, Default)]
pub struct Hierholzer;

/// A choice among candidate next nodes: `(current, previous, candidates)`
/// returns the index of the chosen candidate.
pub(crate) type Pick<'a> = dyn FnMut(u32, Option<u32>, &[u32]) -> usize + 'a;

/// Euler circuit of the component of `s` in the doubled graph, as internal
/// node indices (first == last). `rem[e]` counts unused copies of edge e
/// and `ptr[v]` is v's scan position in its adjacency (both updated).
pub(crate) fn circuit(
    g: &Graph,
    s: u32,
    rem: &mut [u8],
    ptr: &mut [u32],
    mut pick: Option<&mut Pick>,
) -> Vec<u32> {
    let mut stack = vec![s];
    let mut out = Vec::new();
    let mut cands: Vec<u32> = Vec::new();
    let mut cand_e: Vec<u32> = Vec::new();
    while let Some(&v) = stack.last() {
        let next = if let Some(pick) = pick.as_deref_mut() {
            cands.clear();
            cand_e.clear();
            for &(w, e) in g.nbrs(v) {
                if rem[e as usize] > 0 {
                    cands.push(w);
                    cand_e.push(e);
                }
            }
            if cands.is_empty() {
                None
            } else {
                let prev = (stack.len() >= 2).then(|| stack[stack.len() - 2]);
                let i = pick(v, prev, &cands).min(cands.len() - 1);
                Some((cands[i], cand_e[i]))
            }
        } else {
            let end = g.adj_start[v as usize + 1];
            let mut p = ptr[v as usize];
            while p < end && rem[g.adj[p as usize].1 as usize] == 0 {
                p += 1;
            }
            ptr[v as usize] = p;
            (p < end).then(|| g.adj[p as usize])
        };
        match next {
            Some((w, e)) => {
                rem[e as usize] -= 1;
                stack.push(w);
            }
            None => {
                out.push(v);
                stack.pop();
            }
        }
    }
    out.reverse();
    out
}

impl Traversal for Hierholzer {
    fn name(&self) -> &'static str {
        "hierholzer"
    }
    fn plan_report(&self, g: &Graph, start: Option<Point>) -> Result<Planned, Error> {
        let mut rem = vec![2u8; g.edge_count()];
        let mut ptr: Vec<u32> = g.adj_start[..g.node_count()].to_vec();
        let walk = plan_by_component(g, start, |s| {
            Ok(vec![circuit(g, s, &mut rem, &mut ptr, None)])
        })?;
        Ok(Planned::without_fallback(g, walk))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_graphs::figure_3_1;
    use crate::{metrics, validate, Walk};

    /// Figure 3.1: with the thesis's choices while walking, the first
    /// closed subpath is 8-2-1-0-4-0-1-2-3-5-9-8-9-5-3-2-8 (a), and the next
    /// subpath 3-4-7-4-3 is inserted at node 3 giving (b).
    #[test]
    fn figure_3_1_insertion() {
        let g = figure_3_1();
        // the thesis's walk, as the node chosen after each node
        let script: Vec<u32> = vec![2, 1, 0, 4, 0, 1, 2, 3, 5, 9, 8, 9, 5, 3, 2, 8, 4, 7, 4, 3];
        let mut i = 0;
        let mut pick = |_v: u32, _p: Option<u32>, c: &[u32]| {
            let want = g.index_of(script[i]).unwrap();
            i += 1;
            c.iter()
                .position(|&w| w == want)
                .expect("scripted node is available")
        };
        let s = g.index_of(8).unwrap();
        let mut rem = vec![2u8; g.edge_count()];
        let mut ptr = g.adj_start[..g.node_count()].to_vec();
        let c = circuit(&g, s, &mut rem, &mut ptr, Some(&mut pick));
        let ids: Vec<u32> = c.iter().map(|&v| g.ids[v as usize]).collect();
        assert_eq!(
            ids,
            vec![8, 2, 1, 0, 4, 0, 1, 2, 3, 5, 9, 8, 9, 5, 3, 4, 7, 4, 3, 2, 8]
        );
        validate(&g, &Walk::from_segments([ids])).unwrap();
    }

    #[test]
    fn default_choice_is_valid_everywhere() {
        for g in [
            crate::test_graphs::grid(5),
            figure_3_1(),
            crate::test_graphs::random_planar(6, 3),
        ] {
            let w = Hierholzer.plan(&g, None).unwrap();
            validate(&g, &w).unwrap();
            assert_eq!(metrics(&g, &w).fast_travels, 0);
        }
    }
}
