//! The thesis's proposed method (3.3, Algorithms 5-7): plan the first layer
//! once, then update the previous layer's walk for each next layer.
//!
//! - Path breaker (Algorithm 5): a cell is unchanged when the next layer
//!   has the same cell; the nodes of unchanged cells are unchanged nodes;
//!   the other nodes of changed cells are changed nodes. The previous walk
//!   is cut at every changed node (the node dropped, as 3 is dropped from
//!   1-0-2-3-0-2-1-3-0-1-2-3-1 in the example, leaving 1-0-2, 0-2-1, 0-1-2
//!   and the single node 1, which is no subpath).
//! - Subpath enlarger (Algorithm 6): the edge copies the subpaths do not
//!   use are the new connections; each subpath in turn is extended at its
//!   end while a new connection continues it without a U-turn, preferring
//!   an edge with both copies unused ("the bridges must not be burned");
//!   connections left over start new subpaths, enlarged the same way.
//! - Path generator (Algorithm 7): the generator of the converter
//!   ([`crate::converter`]) joins the subpaths.
//!
//! Choices where the text leaves room:
//! - Cells are the faces of each layer's drawing, boundary included
//!   (the `faces` module (src/faces.rs)); a cell is identified by its cyclic sequence of node
//!   ids (counter-clockwise), which is stronger than the thesis's test of
//!   equal node counts (that misses a cell that traded one neighbour for
//!   another). Node ids are the caller's and must persist across layers for
//!   anything to be reused (the planner's topological ids do).
//! - The previous walk is also cut where it steps along an edge the next
//!   layer does not have, or would use an edge a third time, and at
//!   U-turns; so whatever the previous walk and the two graphs are, the
//!   subpaths are U-turn-free pieces of the next graph.
//! - The worked example extends the blue subpath 1-0-2 only at its end and
//!   stops there although its start could still grow, and reverses the
//!   green one only because its end cannot grow at all. So: a subpath is
//!   extended at its end; only if not a single step is possible there, it
//!   is reversed and extended at its other end. Ties between equally good
//!   edges go to the first counter-clockwise (the example's choices depend
//!   on its figure, which the text lacks; a unit test replays them).
//! - Per component, the generator's result is started at the node nearest
//!   to `start` (4.7.1); whatever the generator cannot join, and any U-turn,
//!   is handled by the transition repair (the `transitions` module (src/transitions.rs)), so the
//!   result has no U-turn at any node of degree >= 2 and no travel inside a
//!   component.
//!
//! - When the next layer is the same drawing (same ids, positions and edges,
//!   as on a 2.5D stack) and the previous walk is a valid U-turn-free closed
//!   walk of it, the result of Algorithms 5-7 is known without computing
//!   cells: the previous walk, checked step by step and re-started at the
//!   node nearest to `start` ([`UpdateStats::identical`]).
//!
//! For the first layer (or as a [`Traversal`]) it is modified Hierholzer
//! with the converter fallback.
//!
//! ```
//! use gcz_traverse::{generate, metrics, proposed::Proposed, validate, LayerUpdater, Traversal};
//! let l0 = generate::random_planar(8, 1);
//! let w0 = Proposed.plan(&l0, None).unwrap();
//! let l1 = generate::random_planar(8, 2); // other cells, same node ids
//! let w1 = Proposed.update(&l0, &w0, &l1, None).unwrap();
//! validate(&l1, &w1).unwrap();
//! assert_eq!(metrics(&l1, &w1).u_turns, 0);
//! ```

use crate::components::{forced_u_turns, plan_by_component};
use crate::converter::finish_pieces;
use crate::faces::{face_keys, faces, has_face_key};
use crate::graph::{Graph, NIL};
use crate::hierholzer::Pick;
use crate::{Error, LayerUpdater, Planned, Point, Step, Traversal, Walk};

/// Algorithms 5-7 (and modified Hierholzer for a first layer). Stateless.
#[derive(Clone, Copy, Debug, Default)]
pub struct Proposed;

/// What an update reused.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UpdateStats {
    /// Cells of the next layer found unchanged.
    pub unchanged_cells: usize,
    /// Cells of the next layer in all.
    pub cells: usize,
    /// Edge traversals taken over from the previous walk.
    pub reused_steps: usize,
    /// Subpaths the breaker produced.
    pub subpaths: usize,
    /// Subpaths started from left-over connections.
    pub new_subpaths: usize,
    /// The next layer is the same drawing as the previous one and the
    /// previous walk was a U-turn-free closed walk of it: the walk was only
    /// re-started (what Algorithms 5-7 give then, without computing cells;
    /// `cells` and `unchanged_cells` are then 0).
    pub identical: bool,
}

/// The identical-layer shortcut: a single closed, U-turn-free walk that is
/// valid for `g` is re-started at the node nearest to `start`.
fn reuse_identical(g: &Graph, walk: &Walk, start: Option<Point>) -> Option<Vec<u32>> {
    let mut seq: Vec<u32> = Vec::with_capacity(walk.steps.len());
    let mut used = vec![0u8; g.edge_count()];
    for st in &walk.steps {
        let Step::Node(id) = *st else { return None };
        let v = g.index_of(id)?;
        if let Some(&p) = seq.last() {
            let e = g.edge_between(p, v)? as usize;
            if used[e] == 2 {
                return None;
            }
            used[e] += 1;
            if seq.len() >= 2 && seq[seq.len() - 2] == v {
                return None;
            }
        }
        seq.push(v);
    }
    if seq.len() < 3 || seq[0] != seq[seq.len() - 1] || used.iter().any(|&u| u != 2) {
        return None;
    }
    if seq[1] == seq[seq.len() - 2] && g.deg(seq[0]) > 1 {
        // a U-turn at the join; leave it to the general path
        return None;
    }
    // the start the component planner would choose
    let s = match start {
        Some(p) => g.nearest(p, |_| true)?,
        None => (0..g.node_count() as u32).find(|&v| g.deg(v) > 0)?,
    };
    Some(crate::transitions::finish(seq, s, g.node_count(), |v| {
        g.deg(v) == 1
    }))
}

/// Algorithm 5: changed nodes of `next` (by internal index).
fn changed_nodes(prev: &Graph, next: &Graph, stats: &mut UpdateStats) -> Vec<bool> {
    if prev.same_drawing(next) {
        // the same drawing has the same cells: nothing changed
        let f = faces(prev).len();
        stats.unchanged_cells = f;
        stats.cells = f;
        return vec![false; next.node_count()];
    }
    let nk = face_keys(next);
    let fs = faces(next);
    let mut unchanged = vec![false; next.node_count()];
    let mut face_unchanged = vec![false; fs.len()];
    for (f, k) in nk.iter().enumerate() {
        if has_face_key(prev, *k) {
            face_unchanged[f] = true;
            stats.unchanged_cells += 1;
            for &d in fs.darts(f as u32) {
                unchanged[fs.dart_src[d as usize] as usize] = true;
            }
        }
    }
    stats.cells = fs.len();
    let mut changed = vec![false; next.node_count()];
    for (f, &u) in face_unchanged.iter().enumerate() {
        if u {
            continue;
        }
        for &d in fs.darts(f as u32) {
            let v = fs.dart_src[d as usize] as usize;
            if !unchanged[v] {
                changed[v] = true;
            }
        }
    }
    changed
}

/// Algorithm 5's last loop: cut the previous walk into subpaths of `next`
/// (internal indices), counting the copies they use in `used`.
fn break_walk(next: &Graph, prev_walk: &Walk, changed: &[bool], used: &mut [u8]) -> Vec<Vec<u32>> {
    let mut out: Vec<Vec<u32>> = Vec::new();
    let mut cur: Vec<u32> = Vec::new();
    let flush = |cur: &mut Vec<u32>, out: &mut Vec<Vec<u32>>| {
        if cur.len() >= 2 {
            out.push(std::mem::take(cur));
        } else {
            cur.clear();
        }
    };
    for s in &prev_walk.steps {
        let v = match *s {
            Step::Travel => None,
            Step::Node(id) => next.index_of(id).filter(|&v| !changed[v as usize]),
        };
        let Some(v) = v else {
            flush(&mut cur, &mut out);
            continue;
        };
        if let Some(&p) = cur.last() {
            let e = next.edge_between(p, v);
            let u_turn = cur.len() >= 2 && cur[cur.len() - 2] == v;
            match e {
                Some(e) if used[e as usize] < 2 && !u_turn => {
                    used[e as usize] += 1;
                    cur.push(v);
                }
                Some(e) if used[e as usize] < 2 => {
                    // a U-turn in the previous walk: cut there (Algorithm 3)
                    flush(&mut cur, &mut out);
                    used[e as usize] += 1;
                    cur.push(p);
                    cur.push(v);
                }
                _ => {
                    flush(&mut cur, &mut out);
                    cur.push(v);
                }
            }
        } else {
            cur.push(v);
        }
    }
    flush(&mut cur, &mut out);
    out
}

/// Extends `p` at its end while possible; returns the number of steps.
fn extend_end(g: &Graph, p: &mut Vec<u32>, rem: &mut [u8], mut pick: Option<&mut Pick>) -> usize {
    let mut steps = 0;
    let mut cands: Vec<u32> = Vec::new();
    let mut cand_e: Vec<u32> = Vec::new();
    loop {
        let c = p[p.len() - 1];
        let back = if p.len() >= 2 { p[p.len() - 2] } else { NIL };
        let choice = if let Some(pick) = pick.as_deref_mut() {
            cands.clear();
            cand_e.clear();
            for &(w, e) in g.nbrs(c) {
                if rem[e as usize] > 0 && w != back {
                    cands.push(w);
                    cand_e.push(e);
                }
            }
            if cands.is_empty() {
                None
            } else {
                let i = pick(c, (back != NIL).then_some(back), &cands).min(cands.len() - 1);
                Some((cands[i], cand_e[i]))
            }
        } else {
            let mut best: Option<(u32, u32)> = None;
            for &(w, e) in g.nbrs(c) {
                let r = rem[e as usize];
                if r == 0 || w == back {
                    continue;
                }
                if r == 2 {
                    best = Some((w, e));
                    break;
                }
                if best.is_none() {
                    best = Some((w, e));
                }
            }
            best
        };
        let Some((w, e)) = choice else { break };
        rem[e as usize] -= 1;
        p.push(w);
        steps += 1;
    }
    steps
}

/// Algorithm 6 on subpaths of `g`; `rem` holds the unused copies.
fn enlarge(
    g: &Graph,
    subpaths: &mut Vec<Vec<u32>>,
    rem: &mut [u8],
    mut pick: Option<&mut Pick>,
) -> usize {
    let grow = |p: &mut Vec<u32>, rem: &mut [u8], pick: Option<&mut Pick>| {
        let mut pick = pick;
        if extend_end(g, p, rem, pick.as_deref_mut()) == 0 {
            // the other end, if it can grow at all
            let (s0, s1) = (p[0], p[1]);
            if g.nbrs(s0)
                .iter()
                .any(|&(w, e)| rem[e as usize] > 0 && w != s1)
            {
                p.reverse();
                extend_end(g, p, rem, pick);
            }
        }
    };
    for p in subpaths.iter_mut() {
        grow(p, rem, pick.as_deref_mut());
    }
    let mut new = 0;
    for e in 0..g.edge_count() {
        while rem[e] > 0 {
            rem[e] -= 1;
            let [a, b] = g.edges[e];
            let mut p = vec![a, b];
            grow(&mut p, rem, pick.as_deref_mut());
            subpaths.push(p);
            new += 1;
        }
    }
    new
}

impl Proposed {
    /// [`LayerUpdater::update`] with what it reused.
    pub fn update_report(
        &self,
        prev_graph: &Graph,
        prev_walk: &Walk,
        next: &Graph,
        start: Option<Point>,
    ) -> Result<(Planned, UpdateStats), Error> {
        let mut stats = UpdateStats::default();
        if prev_graph.same_drawing(next) {
            if let Some(seq) = reuse_identical(next, prev_walk, start) {
                stats.identical = true;
                stats.subpaths = 1;
                stats.reused_steps = seq.len() - 1;
                let walk = Walk {
                    steps: seq
                        .iter()
                        .map(|&v| Step::Node(next.ids[v as usize]))
                        .collect(),
                };
                let forced = forced_u_turns(next, &walk);
                return Ok((
                    Planned {
                        walk,
                        u_turns_before_fallback: 0,
                        forced_u_turns: forced,
                    },
                    stats,
                ));
            }
        }
        let changed = changed_nodes(prev_graph, next, &mut stats);
        let mut used = vec![0u8; next.edge_count()];
        let mut subpaths = break_walk(next, prev_walk, &changed, &mut used);
        stats.subpaths = subpaths.len();
        stats.reused_steps = subpaths.iter().map(|p| p.len() - 1).sum();
        let mut rem: Vec<u8> = used.iter().map(|&u| 2 - u).collect();
        stats.new_subpaths = enlarge(next, &mut subpaths, &mut rem, None);
        let (comp, ncomp) = next.components();
        let mut by_comp: Vec<Vec<Vec<u32>>> = vec![Vec::new(); ncomp];
        let comp = comp.to_vec();
        for p in subpaths {
            let c = comp[p[0] as usize];
            by_comp[c as usize].push(p);
        }
        let walk = plan_by_component(next, start, |s| {
            let pieces = std::mem::take(&mut by_comp[comp[s as usize] as usize]);
            Ok(vec![finish_pieces(next, pieces, s, &[])])
        })?;
        let forced = forced_u_turns(next, &walk);
        Ok((
            Planned {
                walk,
                u_turns_before_fallback: 0,
                forced_u_turns: forced,
            },
            stats,
        ))
    }
}

impl LayerUpdater for Proposed {
    fn update(
        &self,
        prev_graph: &Graph,
        prev_walk: &Walk,
        next: &Graph,
        start: Option<Point>,
    ) -> Result<Walk, Error> {
        self.update_report(prev_graph, prev_walk, next, start)
            .map(|(p, _)| p.walk)
    }
}

impl Traversal for Proposed {
    fn name(&self) -> &'static str {
        "proposed"
    }
    fn plan_report(&self, g: &Graph, start: Option<Point>) -> Result<Planned, Error> {
        crate::modified_hierholzer::ModifiedHierholzer.plan_report(g, start)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::converter::generate;
    use crate::test_graphs::{grid, layer0, layer1, random_planar};
    use crate::{metrics, validate};

    fn ids(g: &Graph, v: &[u32]) -> Vec<u32> {
        v.iter().map(|&i| g.ids[i as usize]).collect()
    }

    /// Section 3.3 with Table 3.1, step by step.
    #[test]
    fn thesis_example_3_3() {
        let (l0, l1) = (layer0(), layer1());
        let w0 = Walk::from_segments([vec![1, 0, 2, 3, 0, 2, 1, 3, 0, 1, 2, 3, 1]]);
        validate(&l0, &w0).unwrap();
        assert_eq!(metrics(&l0, &w0).u_turns, 0);
        // cells: only a = 0,1,2 is unchanged; changed nodes 3, 4, 5
        let mut stats = UpdateStats::default();
        let changed = changed_nodes(&l0, &l1, &mut stats);
        assert_eq!(stats.unchanged_cells, 1);
        assert_eq!(stats.cells, 5); // a, b, c, d and the boundary
        let ch: Vec<u32> = (0..6)
            .filter(|&i| changed[l1.index_of(i).unwrap() as usize])
            .collect();
        assert_eq!(ch, vec![3, 4, 5]);
        // breaker
        let mut used = vec![0u8; l1.edge_count()];
        let mut subs = break_walk(&l1, &w0, &changed, &mut used);
        let got: Vec<Vec<u32>> = subs.iter().map(|p| ids(&l1, p)).collect();
        assert_eq!(got, vec![vec![1, 0, 2], vec![0, 2, 1], vec![0, 1, 2]]);
        // enlarger, replaying the thesis's choices at its ties
        let script = [3u32, 4, 5, 0, 4, 5, 3, 2, 5, 3, 4, 1];
        let mut i = 0;
        let mut pick = |_c: u32, _p: Option<u32>, cands: &[u32]| {
            let want = l1.index_of(script[i]).unwrap();
            i += 1;
            cands
                .iter()
                .position(|&w| w == want)
                .expect("scripted choice available")
        };
        let mut rem: Vec<u8> = used.iter().map(|&u| 2 - u).collect();
        let new = enlarge(&l1, &mut subs, &mut rem, Some(&mut pick));
        assert_eq!(new, 0, "all connections used by the enlargement");
        let got: Vec<Vec<u32>> = subs.iter().map(|p| ids(&l1, p)).collect();
        assert_eq!(
            got,
            vec![
                vec![1, 0, 2, 3, 4, 5, 0],
                vec![0, 2, 1, 4, 5, 3, 2],
                vec![2, 1, 0, 5, 3, 4, 1],
            ]
        );
        // generator
        let gen = generate(subs, l1.node_count());
        assert!(gen.left.is_empty());
        assert_eq!(
            ids(&l1, &gen.main),
            vec![1, 0, 2, 3, 4, 5, 0, 2, 1, 4, 5, 3, 2, 1, 0, 5, 3, 4, 1]
        );
        // and the default choices give a valid, U-turn-free walk too
        let w1 = Proposed.update(&l0, &w0, &l1, None).unwrap();
        validate(&l1, &w1).unwrap();
        assert_eq!(metrics(&l1, &w1).u_turns, 0);
        assert_eq!(metrics(&l1, &w1).fast_travels, 0);
    }

    #[test]
    fn an_unchanged_layer_reuses_the_whole_walk() {
        let g = grid(6);
        let w0 = Proposed.plan(&g, None).unwrap();
        let g1 = grid(6);
        let (p, st) = Proposed
            .update_report(&g, &w0, &g1, g.position(w0.last().unwrap()))
            .unwrap();
        assert_eq!(p.walk, w0);
        assert_eq!(st.reused_steps, 2 * g.edge_count());
        assert!(st.identical);
        // the general path (a copy with one node moved a hair is another
        // drawing whose cells are all unchanged) gives the same walk
        let (mut nodes, edges): (Vec<_>, Vec<_>) = (g.nodes().collect(), g.edges().collect());
        nodes[5].1.x += 1e-9;
        let g2 = Graph::new(nodes, edges).unwrap();
        let (p2, st2) = Proposed
            .update_report(&g, &w0, &g2, g.position(w0.last().unwrap()))
            .unwrap();
        assert!(!st2.identical);
        assert_eq!(st2.unchanged_cells, st2.cells);
        assert_eq!(p2.walk, w0);
        // started elsewhere, it is the same walk re-started
        let (p3, _) = Proposed
            .update_report(&g, &w0, &g1, Some(Point::new(3.0, 3.0)))
            .unwrap();
        assert_eq!(p3.walk.first(), Some(crate::generate::grid_id(6, 3, 3)));
        validate(&g1, &p3.walk).unwrap();
        assert_eq!(metrics(&g1, &p3.walk).u_turns, 0);
    }

    #[test]
    fn changed_layers_stay_valid() {
        let mut g = random_planar(7, 0);
        let mut w = Proposed.plan(&g, None).unwrap();
        for seed in 1..6 {
            let n = random_planar(7, seed);
            let w1 = Proposed
                .update(&g, &w, &n, g.position(w.last().unwrap()))
                .unwrap();
            validate(&n, &w1).unwrap();
            let m = metrics(&n, &w1);
            assert_eq!((m.u_turns, m.fast_travels), (0, 0));
            g = n;
            w = w1;
        }
    }
}
