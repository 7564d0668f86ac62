//! The incremental core of [`crate::proposed::Proposed`]: keep what the
//! previous walk did wherever the layer did not change, re-plan only where
//! it did.
//!
//! A closed double tracing is, at every node, a pairing of the node's
//! edge ends (see the `transitions` module). Between two layers:
//!
//! 1. **Diff** (the path breaker's "which nodes changed"): the two graphs'
//!    sorted edge keys (`(min id, max id)`, kept by [`Graph::new`]) are
//!    merged in one pass. A node is *changed* when it is the end of an edge
//!    that only one of the layers has (so new and vanished nodes and every
//!    node whose set of neighbours differs); every other node has the same
//!    neighbours, by id, in both layers.
//! 2. **Cut**: the previous walk is cut at every occurrence of a changed
//!    node and wherever it steps along an edge the next layer lacks. What is
//!    left are *runs*: maximal pieces that traverse only edges both layers
//!    have and turn only at unchanged nodes. They are copied as they are;
//!    every pairing at an unchanged node is kept.
//! 3. **Splice** (subpath enlarger and path generator in one): at every
//!    changed node the ends of its runs and of its new edges (two copies
//!    each) are paired directly, copy 0 of the j-th neighbour's edge with
//!    copy 1 of the next neighbour's, so no pair is a U-turn (a chain of
//!    changed two-neighbour nodes, the outline between two wall crossings,
//!    is gone straight through; one whose two edges are both new is not
//!    paired at all: a path of them is one link with two copies, written
//!    node by node). That is a set of closed walks (loops);
//!    the loops through a common changed node are merged there by
//!    re-pairing two of its pairs (the `transitions` module's loop change:
//!    one of the two re-pairings is always U-turn-free), while the walk is
//!    written out: the first time the walk reaches a node, every other
//!    loop through it is claimed and spliced in there. No multigraph is
//!    built and nothing is searched: O(ends) for the changed region.
//!
//! So the work is one merge of the edge keys and one pass over the previous
//! walk (both linear with a small constant: no cells, no hashing), plus
//! planning proportional to the changed region. Several pieces of one
//! island (which can only meet at unchanged nodes) go to the transition repair of the `transitions`
//! module, which always succeeds.
//!
//! The previous walk may be anything: the cut pass checks every step
//! against the next graph (an edge of it, at most two traversals, no
//! U-turn at a node of degree >= 2) and cuts where a check fails, then
//! makes the ends of those cuts, and the ends of edges whose copies the
//! walk left unused, splice nodes too (a second pass; never needed for a
//! walk that the updater produced for the previous layer).

mod assemble;
mod cut;
mod diff;
mod pair;
#[cfg(test)]
mod tests;

use crate::graph::{Graph, NIL};
use crate::{NodeId, Point, Step, Traversal, Walk};
use assemble::{assemble, Circuit};

/// What an update did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct SpliceStats {
    pub changed_nodes: usize,
    pub added_edges: usize,
    pub removed_edges: usize,
    pub runs: usize,
    pub reused_steps: usize,
    /// Passes over the previous walk (1 unless it needed extra cuts).
    pub passes: usize,
    /// Whether the transition repair had to finish the job.
    pub repaired: bool,
    /// Whether the previous walk was the one issued for the previous graph.
    pub trusted: bool,
    /// More than half the nodes changed: planned afresh (modified
    /// Hierholzer) instead.
    pub replanned: bool,
    /// Closed walks the splice made.
    pub circuits: usize,
    /// Splice nodes with two neighbours (the pairing there is forced:
    /// straight through).
    pub two_neighbour: usize,
    /// Loops of the first pairing merged into a walk by a re-pairing.
    pub merges: usize,
    /// Free splice nodes (in chains, see [`Splice::pair_ends`]).
    pub chained: usize,
}

/// A run: positions `a.0..=a.1` of the previous walk's steps, then (for a
/// run across the closing point of a closed segment) `b.0 + 1..=b.1`.
#[derive(Clone, Copy, Debug)]
struct Run {
    a: (u32, u32),
    b: Option<(u32, u32)>,
    /// Splice nodes (local numbers) of the first and last node.
    s: u32,
    t: u32,
    /// Ids of the second and the next-to-last node.
    second: NodeId,
    penult: NodeId,
}

/// In the trusted cut's marks: a node of the previous graph only.
const ABSENT: u32 = NIL - 1;

/// In a leg number: a chain (else a run).
const CHAIN: u32 = 1 << 31;
/// A free splice node (see [`Splice::pair_ends`]) not yet in a chain, and
/// one already in a chain.
const FREE: u8 = 255;
const VISITED: u8 = 254;

/// A chain of free nodes between splice nodes `x` and `y` (splice
/// numbers): its nodes from `x` on are `chain_steps[lo..hi]`.
#[derive(Clone, Copy, Debug)]
struct Chain {
    lo: u32,
    hi: u32,
    x: u32,
    y: u32,
}

#[inline]
fn id_at(steps: &[Step], q: u32) -> NodeId {
    match steps[q as usize] {
        Step::Node(id) => id,
        // runs only span node steps
        Step::Travel => NIL,
    }
}

/// What the updater keeps from one update to the next: the walk it last
/// returned, which it may then trust, and the buffers of an update (an
/// update of a small change should not pay for allocating them). Owned by
/// the caller (in [`crate::proposed::ProposedUpdater`]); the buffers' contents
/// do not carry from one update to the next, only the issued walk does.
#[derive(Default)]
pub(crate) struct State {
    issued: Issued,
    bufs: Bufs,
}

/// The walk the updater last returned (node ids, NIL for a travel) and the
/// [`Graph::serial`] of its graph (0: none).
#[derive(Default)]
struct Issued {
    serial: u64,
    ids: Vec<NodeId>,
}

impl State {
    /// Records `steps` as the walk the updater may trust for `g` (call
    /// only with walks that passed every guarantee for it): when it comes
    /// back as the previous layer's walk, it is known to be a valid double
    /// tracing of `g` without U-turns but forced ones, and the updater need
    /// not check its steps, only that they are these. One walk, the last
    /// one, in a buffer that is reused: a walk through a node with id NIL
    /// (the copy's mark for a travel) is not recorded.
    pub(crate) fn issue(&mut self, g: &Graph, steps: &[Step]) {
        let Issued { serial, ids } = &mut self.issued;
        ids.clear();
        // one pass that maps (vectorised), then a count of the NIL
        // entries: as many as travels unless a step names a node NIL
        ids.extend(steps.iter().map(|s| match *s {
            Step::Node(id) => id,
            Step::Travel => NIL,
        }));
        let nils = ids.iter().filter(|&&x| x == NIL).count();
        let ok = nils == 0 || !steps.contains(&Step::Node(NIL));
        *serial = if ok { g.serial } else { 0 };
    }

    /// The recorded walk, if it was recorded for `g` and has `len` steps
    /// (the record is taken: [`State::give_back`] returns its buffer).
    fn take_issued(&mut self, g: &Graph, len: usize) -> Option<Vec<NodeId>> {
        let c = &mut self.issued;
        if c.serial != 0 && c.serial == g.serial && c.ids.len() == len {
            c.serial = 0;
            Some(std::mem::take(&mut c.ids))
        } else {
            None
        }
    }

    /// Returns a taken record's buffer for the next [`State::issue`].
    fn give_back(&mut self, ids: Vec<NodeId>) {
        let c = &mut self.issued;
        if c.ids.capacity() < ids.capacity() {
            c.serial = 0;
            c.ids = ids;
        }
    }
}

/// Buffers of an update (see [`State`]).
#[derive(Default)]
struct Bufs {
    /// Splice-node number of each node of the next graph (NIL: unchanged).
    loc: Vec<u32>,
    /// Ids of the previous graph's nodes at vanished edges that `g` lacks.
    absent: Vec<NodeId>,
    /// Node of `g` of each splice node.
    node: Vec<u32>,
    runs: Vec<Run>,
    /// Whole segments of the previous walk kept as they are: `[lo, hi)`.
    closed: Vec<(u32, u32)>,
    /// Edges of `g` to re-plan (nodes of `g`) and their copies left.
    h_phys: Vec<[u32; 2]>,
    h_rem: Vec<u8>,
    /// Per end (`2 * local entry + copy`, see [`Splice::pair_ends`]): the
    /// end across its run, new edge copy or chain copy, its leg (run `2k`:
    /// from the run's start, `2k + 1`: from its end; the same with CHAIN
    /// for a chain; NIL: a new edge), the end it is paired with at its
    /// node, its loop, the node across its entry.
    elink: Vec<u32>,
    eleg: Vec<u32>,
    epair: Vec<u32>,
    elab: Vec<u32>,
    efar: Vec<u32>,
    /// Per splice node: local entry minus adjacency entry (wrapping).
    shift: Vec<u32>,
    /// Copies of each local entry taken so far.
    ecnt: Vec<u8>,
    /// Whether each splice node's loops were merged into the walk.
    scanned: Vec<bool>,
    /// Per splice node: FREE / VISITED for a free one (a chain node), else 0.
    free: Vec<u8>,
    /// The splice nodes that are not free (splice numbers).
    jn: Vec<u32>,
    chains: Vec<Chain>,
    chain_steps: Vec<Step>,
    /// Splice number (or NIL, or ABSENT) by node id, for the trusted cut.
    mark: Vec<u32>,
    specials: Vec<(u32, u32)>,
    used: Vec<u8>,
    added: Vec<[u32; 2]>,
    /// The diff's keys only the previous / the next layer has.
    gone: Vec<u64>,
    new: Vec<u64>,
}

/// Working state of one update.
struct Splice<'a> {
    g: &'a Graph,
    steps: &'a [Step],
    /// The walk the updater issued for the previous graph, if it may be the
    /// previous walk: then a step from an unchanged node follows an edge
    /// both layers have, and every such edge is traversed exactly twice
    /// (the trusted cut checks that the steps are the issued ones).
    cert: Option<Vec<NodeId>>,
    trusted: bool,
    kept_steps: usize,
    b: Bufs,
}

impl<'a> Splice<'a> {
    fn flag(&mut self, v: u32) {
        if self.b.loc[v as usize] == NIL {
            self.b.loc[v as usize] = self.b.node.len() as u32;
            self.b.node.push(v);
        }
    }
}

/// Plans `next` afresh with modified Hierholzer (the same guarantees as a
/// splice).
fn plan_afresh(next: &Graph, start: Option<Point>) -> Walk {
    crate::modified_hierholzer::ModifiedHierholzer
        .plan_report(next, start)
        .map(|p| p.walk)
        .unwrap_or_default()
}

/// Updates `prev_walk` (a walk of `prev`, or anything) into a walk of
/// `next` started at the node nearest to `start`, islands nearest-first.
/// `state` is what the updater kept from the last update: `prev_walk` is
/// trusted (its steps are not checked) if it is the walk recorded there
/// for `prev` (see [`State::issue`]).
pub(crate) fn update(
    state: &mut State,
    prev: &Graph,
    prev_walk: &Walk,
    next: &Graph,
    start: Option<Point>,
) -> (Walk, SpliceStats) {
    let mut st = SpliceStats::default();
    let n = next.node_count();
    let cert = state.take_issued(prev, prev_walk.steps.len());
    let mut b = std::mem::take(&mut state.bufs);
    b.loc.clear();
    b.loc.resize(n, NIL);
    b.node.clear();
    b.absent.clear();
    b.runs.clear();
    b.closed.clear();
    b.h_phys.clear();
    b.h_rem.clear();
    let mut sp = Splice {
        g: next,
        steps: &prev_walk.steps,
        trusted: cert.is_some(),
        cert,
        kept_steps: 0,
        b,
    };
    let mut added = std::mem::take(&mut sp.b.added);
    let removed = sp.diff(prev, &mut added);
    st.changed_nodes = sp.b.node.len();
    st.added_edges = added.len();
    st.removed_edges = removed;
    if 2 * st.changed_nodes > n {
        // most of the layer changed: splicing would cost more than
        // planning it afresh, which gives the same guarantees
        st.replanned = true;
        sp.b.added = added;
        state.bufs = sp.b;
        return (plan_afresh(next, start), st);
    }
    let mut used = std::mem::take(&mut sp.b.used);
    used.clear();
    if !sp.trusted {
        used.resize(next.edge_count(), 0);
    }
    // The first pass cuts at the changed nodes. A walk that is not this
    // updater's own may need more: a second pass cuts at the ends the
    // first made elsewhere, a third at the ends of edges it left (partly)
    // unused. Those sets do not depend on the cuts, so it settles.
    let mut whole_edges;
    loop {
        st.passes += 1;
        if st.passes > 4 {
            // cannot happen (see above); plan from scratch rather than fail
            debug_assert!(false, "the cut passes did not settle");
            let w = crate::modified_hierholzer::ModifiedHierholzer
                .plan_report(next, start)
                .map(|p| p.walk)
                .unwrap_or_default();
            st.repaired = true;
            return (w, st);
        }
        let complete = if sp.trusted {
            sp.cut_trusted()
        } else {
            sp.cut(&mut used)
        };
        if !complete {
            if sp.trusted {
                // not the issued walk after all (or not as one must be)
                sp.trusted = false;
                used.clear();
                used.resize(next.edge_count(), 0);
            }
            continue;
        }
        let expect_kept = 2 * (next.edge_count() - added.len());
        if sp.trusted {
            if sp.kept_steps == expect_kept {
                whole_edges = false;
                break;
            }
            // cannot happen for an issued walk; check everything instead
            debug_assert!(false, "an issued walk did not cover the graph");
            sp.trusted = false;
            used.clear();
            used.resize(next.edge_count(), 0);
            continue;
        }
        let added_unused = added.iter().all(|&[a, b]| {
            next.edge_between(a, b)
                .is_some_and(|e| used[e as usize] == 0)
        });
        if sp.kept_steps == expect_kept && added_unused {
            whole_edges = false;
            break;
        }
        // copies other than the new edges' are left: re-plan all edges
        // with unused copies, their ends become splice nodes
        whole_edges = true;
        let before = sp.b.node.len();
        for (e, &[a, b]) in next.edges.iter().enumerate() {
            if used[e] < 2 {
                sp.flag(a);
                sp.flag(b);
            }
        }
        if sp.b.node.len() == before {
            break;
        }
    }
    if whole_edges {
        for (e, &[a, b]) in next.edges.iter().enumerate() {
            if used[e] < 2 {
                sp.b.h_phys.push([a, b]);
                sp.b.h_rem.push(2 - used[e]);
            }
        }
    } else {
        for &[a, b] in &added {
            sp.b.h_phys.push([a, b]);
            sp.b.h_rem.push(2);
        }
    }
    st.runs = sp.b.runs.len() + sp.b.closed.len();
    st.reused_steps = sp.kept_steps;
    st.two_neighbour = sp.b.node.iter().filter(|&&v| next.deg(v) == 2).count();
    // circuits: the splice's, then the kept closed segments
    let mut circuits: Vec<Circuit> = Vec::new();
    if !sp.pair_ends(&mut circuits, &mut st.merges) {
        // cannot happen (every end is accounted for); plan from scratch
        // rather than fail
        debug_assert!(false, "the ends of the splice do not add up");
        sp.b.used = used;
        sp.b.added = added;
        st.repaired = true;
        state.bufs = sp.b;
        return (plan_afresh(next, start), st);
    }
    st.circuits = circuits.len();
    st.chained = sp.b.node.len() - sp.b.jn.len();
    for &(lo, hi) in &sp.b.closed {
        circuits.push(Circuit::Kept(lo, hi));
    }
    let walk = assemble(next, &prev_walk.steps, circuits, start, &mut st);
    st.trusted = sp.trusted;
    sp.b.used = used;
    sp.b.added = added;
    if let Some(c) = sp.cert.take() {
        state.give_back(c);
    }
    state.bufs = sp.b;
    (walk, st)
}
