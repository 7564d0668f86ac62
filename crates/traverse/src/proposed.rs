//! The thesis's proposed method (3.3, Algorithms 5-7): plan the first layer
//! once, then update the previous layer's walk for each next layer instead
//! of planning it from scratch.
//!
//! [`ProposedUpdater`] does the update incrementally (the `splice` module
//! (src/splice/) has the details):
//!
//! - Path breaker (Algorithm 5): the changed nodes are found by diffing the
//!   two layers' edge sets (sorted `(min id, max id)` keys, one merge pass):
//!   a node is changed when an edge at it exists in only one layer. The
//!   previous walk is cut at every occurrence of a changed node and where it
//!   uses an edge the next layer lacks; the pieces left (runs) are copied
//!   as they are.
//! - Subpath enlarger and path generator (Algorithms 6-7): the runs' ends
//!   (all at changed nodes) are joined through the new edges (both copies)
//!   and through each other by modified Hierholzer (no U-turn where another
//!   edge is left, edges with both copies unused first, closed subwalks
//!   inserted where they fit, reversed if need be) on the small multigraph
//!   of changed nodes, new edges and runs.
//! - What that leaves (U-turns it could not avoid, several pieces of one
//!   island) goes to the transition repair (the `transitions` module
//!   (src/transitions.rs)), so the result has no U-turn at any node of
//!   degree >= 2 and no travel inside a component.
//!
//! The cost is one merge of the edge keys and one checked pass over the
//! previous walk, plus work proportional to the changed region: no cells
//! are computed.
//!
//! Differences from the thesis's text, where it leaves room or where the
//! incremental form is stronger:
//! - "Changed" is decided on edges, not on cells: the thesis compares cells
//!   by their node counts, which misses a cell that traded one neighbour for
//!   another; comparing neighbour sets by node id is exact. A node whose
//!   edges persist keeps every turn the previous walk made there.
//! - A changed node is not dropped from the walk: the walk is only cut
//!   there, so traversals of edges both layers have are kept even at
//!   changed nodes; only the turns at changed nodes are re-planned.
//! - The previous walk is also cut where it steps along an edge the next
//!   layer does not have, would use an edge a third time, or makes a
//!   U-turn at a node of degree >= 2; so whatever the previous walk and the
//!   two graphs are, the runs are U-turn-free pieces of the next graph.
//!
//! [`ProposedCells`] is the literal reading: cells (faces of the drawing)
//! compared by their cyclic sequence of node ids, changed nodes dropped,
//! Algorithm 6's enlarger and the converter's generator. It reproduces the
//! worked example of section 3.3 step by step (a unit test) and costs the
//! cells of both layers.
//!
//! For the first layer (or as a [`Traversal`]) both are modified
//! Hierholzer with the converter fallback.
//!
//! ```
//! use gcz_traverse::{generate, metrics, validate, LayerUpdater, ProposedUpdater};
//! let mut up = ProposedUpdater::new(); // one per print
//! let l0 = generate::random_planar(8, 1);
//! let w0 = up.plan_first(&l0, None).unwrap();
//! let l1 = generate::random_planar(8, 2); // other cells, same node ids
//! let w1 = up.update(&l0, &w0, &l1, None).unwrap();
//! validate(&l1, &w1).unwrap();
//! assert_eq!(metrics(&l1, &w1).u_turns, 0);
//! ```

use crate::components::{forced_u_turns, plan_by_component};
use crate::converter::finish_pieces;
use crate::faces::{face_keys, faces, has_face_key};
use crate::graph::{Graph, NIL};
use crate::hierholzer::Pick;
use crate::{Error, LayerUpdater, Planned, Point, Step, Traversal, Walk};

/// The proposed method as a [`Traversal`]: one layer planned from scratch
/// (modified Hierholzer with the converter fallback). Layer after layer,
/// plan with a [`ProposedUpdater`], which updates the previous walk.
#[derive(Clone, Copy, Debug, Default)]
pub struct Proposed;

/// Algorithms 5-7, incremental: the [`LayerUpdater`] of the proposed
/// method, and what it keeps between layers, owned by the caller. Create
/// one per print (per sequence of layers), plan the first layer with it
/// ([`LayerUpdater::plan_first`], modified Hierholzer) and update each
/// next layer with it ([`LayerUpdater::update`]).
///
/// What it keeps is the walk it last returned (with the identity of its
/// graph) and the buffers of an update. When that walk comes back as the
/// previous layer's walk, the updater trusts it: it only compares the
/// steps with the ones it recorded instead of checking each step against
/// the next graph. Any other walk (one of another algorithm, one it
/// returned earlier, one changed since) is checked step by step, which
/// gives an equally valid walk. So an update is a function of its
/// arguments and this state, and two prints planned side by side need one
/// updater each (or they lose the trust, not the correctness).
#[derive(Default)]
pub struct ProposedUpdater {
    state: crate::splice::State,
}

impl std::fmt::Debug for ProposedUpdater {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ProposedUpdater").finish_non_exhaustive()
    }
}

/// Algorithms 5-7 as the thesis words them, a [`LayerUpdater`] for
/// following the thesis step by step or comparing with it: cells (faces of
/// the drawing) compared by their cyclic sequence of node ids, the walk
/// broken at the changed nodes (which are dropped), Algorithm 6's enlarger
/// and the converter's generator. It reproduces the worked example of
/// section 3.3 and gives walks as valid as [`ProposedUpdater`]'s, but
/// computes the cells of both layers and re-plans more, so it is slower;
/// `gcz plan` and [`crate::by_name`] use [`ProposedUpdater`] (and
/// [`Proposed`]). Stateless; for a first layer, modified Hierholzer (as
/// [`Traversal`] too).
///
/// ```
/// use gcz_traverse::{generate, validate, LayerUpdater, ProposedCells};
/// let l0 = generate::random_planar(8, 1);
/// let w0 = ProposedCells.plan_first(&l0, None).unwrap();
/// let l1 = generate::random_planar(8, 2);
/// let (p, st) = ProposedCells.update_report(&l0, &w0, &l1, None).unwrap();
/// validate(&l1, &p.walk).unwrap();
/// assert!(st.unchanged_cells <= st.cells);
/// ```
#[derive(Clone, Copy, Debug, Default)]
pub struct ProposedCells;

/// What an update reused.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UpdateStats {
    /// [`ProposedUpdater`]: nodes at an edge only one of the layers has (counted
    /// until more than half the nodes are, when the layer is replanned).
    pub changed_nodes: usize,
    /// [`ProposedUpdater`]: edges of the next layer the previous lacks, and the
    /// other way round.
    pub added_edges: usize,
    pub removed_edges: usize,
    /// [`ProposedUpdater`]: whether the transition repair had to finish the walk.
    pub repaired: bool,
    /// [`ProposedUpdater`]: whether the previous walk was the one it issued for
    /// the previous graph (then its steps need no checking).
    pub trusted: bool,
    /// [`ProposedUpdater`]: more than half of the next layer's nodes changed, so
    /// it was planned from scratch (modified Hierholzer), which is cheaper
    /// then and gives the same guarantees.
    pub replanned: bool,
    /// [`ProposedCells`]: cells of the next layer found unchanged.
    pub unchanged_cells: usize,
    /// [`ProposedCells`]: cells of the next layer in all.
    pub cells: usize,
    /// Edge traversals taken over from the previous walk.
    pub reused_steps: usize,
    /// [`ProposedUpdater`]: changed nodes with two neighbours (on a sliced mesh,
    /// the outline between two wall crossings): the splice's pairing there
    /// is forced, straight through.
    pub two_neighbour: usize,
    /// [`ProposedUpdater`]: loops of the splice's first pairing that were merged
    /// into a walk by a re-pairing at a changed node.
    pub merges: usize,
    /// [`ProposedUpdater`]: changed two-neighbour nodes whose both edges are new
    /// (chain nodes: the walk goes straight through, no pairing there).
    pub chained: usize,
    /// Subpaths the breaker produced (runs, for [`ProposedUpdater`]).
    pub subpaths: usize,
    /// [`ProposedCells`]: subpaths started from left-over connections.
    pub new_subpaths: usize,
    /// [`ProposedUpdater`]: no node changed. [`ProposedCells`]: the next layer is
    /// the same drawing as the previous one and the previous walk was a
    /// U-turn-free closed walk of it: the walk was only re-started (what
    /// Algorithms 5-7 give then, without computing cells; `cells` and
    /// `unchanged_cells` are then 0).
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

impl ProposedUpdater {
    /// An updater that has issued no walk yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// [`LayerUpdater::plan_first`] with what the algorithm did (see
    /// [`Traversal::plan_report`]).
    pub fn plan_report(&mut self, g: &Graph, start: Option<Point>) -> Result<Planned, Error> {
        let p = Proposed.plan_report(g, start)?;
        self.state.issue(g, &p.walk.steps);
        Ok(p)
    }

    /// [`LayerUpdater::update`] with what it reused.
    pub fn update_report(
        &mut self,
        prev_graph: &Graph,
        prev_walk: &Walk,
        next: &Graph,
        start: Option<Point>,
    ) -> Result<(Planned, UpdateStats), Error> {
        let (walk, sp) = crate::splice::update(&mut self.state, prev_graph, prev_walk, next, start);
        let stats = UpdateStats {
            changed_nodes: sp.changed_nodes,
            added_edges: sp.added_edges,
            removed_edges: sp.removed_edges,
            repaired: sp.repaired,
            trusted: sp.trusted,
            replanned: sp.replanned,
            reused_steps: sp.reused_steps,
            two_neighbour: sp.two_neighbour,
            merges: sp.merges,
            chained: sp.chained,
            subpaths: sp.runs,
            identical: sp.changed_nodes == 0,
            ..Default::default()
        };
        self.state.issue(next, &walk.steps);
        Ok((Planned::without_fallback(next, walk), stats))
    }
}

impl LayerUpdater for ProposedUpdater {
    fn plan_first(&mut self, g: &Graph, start: Option<Point>) -> Result<Walk, Error> {
        self.plan_report(g, start).map(|p| p.walk)
    }
    fn update(
        &mut self,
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

impl ProposedCells {
    /// [`LayerUpdater::update`] with what it reused (it keeps nothing
    /// between layers).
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
        Ok((Planned::without_fallback(next, walk), stats))
    }
}

impl LayerUpdater for ProposedCells {
    fn plan_first(&mut self, g: &Graph, start: Option<Point>) -> Result<Walk, Error> {
        self.plan(g, start)
    }
    fn update(
        &mut self,
        prev_graph: &Graph,
        prev_walk: &Walk,
        next: &Graph,
        start: Option<Point>,
    ) -> Result<Walk, Error> {
        self.update_report(prev_graph, prev_walk, next, start)
            .map(|(p, _)| p.walk)
    }
}

impl Traversal for ProposedCells {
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
        let mut up = ProposedUpdater::new();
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
        // and the default choices give a valid, U-turn-free walk too, as
        // does the incremental updater (which finds every node but 2
        // changed: 0, 1 and 3 have other neighbours, 4 and 5 are new)
        let w1 = ProposedCells.update(&l0, &w0, &l1, None).unwrap();
        validate(&l1, &w1).unwrap();
        assert_eq!(metrics(&l1, &w1).u_turns, 0);
        assert_eq!(metrics(&l1, &w1).fast_travels, 0);
        let (p, st) = up.update_report(&l0, &w0, &l1, None).unwrap();
        validate(&l1, &p.walk).unwrap();
        assert_eq!(metrics(&l1, &p.walk).u_turns, 0);
        assert_eq!(metrics(&l1, &p.walk).fast_travels, 0);
        // (the diff stops counting once more than half the nodes changed;
        // the layer is then planned afresh)
        assert!(st.replanned);
        assert!(st.changed_nodes > 3);
    }

    #[test]
    fn an_unchanged_layer_reuses_the_whole_walk() {
        let mut up = ProposedUpdater::new();
        let g = grid(6);
        let w0 = up.plan_first(&g, None).unwrap();
        let g1 = grid(6);
        // a copy with one node moved a hair: another drawing, same edges
        // and cells
        let (mut nodes, edges): (Vec<_>, Vec<_>) = (g.nodes().collect(), g.edges().collect());
        nodes[5].1.x += 1e-9;
        let g2 = Graph::new(nodes, edges).unwrap();
        let end = g.position(w0.last().unwrap());
        for next in [&g1, &g2] {
            let (p, st) = up.update_report(&g, &w0, next, end).unwrap();
            assert_eq!(p.walk, w0);
            assert_eq!(st.reused_steps, 2 * g.edge_count());
            assert!(st.identical);
            assert_eq!((st.changed_nodes, st.subpaths), (0, 1));
        }
        let (p, st) = ProposedCells.update_report(&g, &w0, &g1, end).unwrap();
        assert_eq!(p.walk, w0);
        assert_eq!(st.reused_steps, 2 * g.edge_count());
        assert!(st.identical);
        // the general path of the cell test gives the same walk
        let (p2, st2) = ProposedCells.update_report(&g, &w0, &g2, end).unwrap();
        assert!(!st2.identical);
        assert_eq!(st2.unchanged_cells, st2.cells);
        assert_eq!(p2.walk, w0);
        // started elsewhere, it is the same walk re-started
        for w in [
            up.update(&g, &w0, &g1, Some(Point::new(3.0, 3.0))).unwrap(),
            ProposedCells
                .update(&g, &w0, &g1, Some(Point::new(3.0, 3.0)))
                .unwrap(),
        ] {
            assert_eq!(w.first(), Some(crate::generate::grid_id(6, 3, 3)));
            validate(&g1, &w).unwrap();
            assert_eq!(metrics(&g1, &w).u_turns, 0);
        }
    }

    #[test]
    fn changed_layers_stay_valid() {
        let updaters: [Box<dyn LayerUpdater>; 2] =
            [Box::new(ProposedUpdater::new()), Box::new(ProposedCells)];
        for mut up in updaters {
            let mut g = random_planar(7, 0);
            let mut w = up.plan_first(&g, None).unwrap();
            for seed in 1..6 {
                let n = random_planar(7, seed);
                let w1 = up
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
}
