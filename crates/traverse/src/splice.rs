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

use crate::graph::{Graph, KEY_END, NIL};
use crate::transitions::{finish, repaired, rotation_point};
use crate::{NodeId, Point, Step, Traversal, Walk};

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

/// One step of a branchless merge: both keys are written, the one missing
/// on the other side is kept. No bounds checks: the callers' stoppers
/// (see [`merge_diff`]) keep `i` and `j` in their slices and `ng <= i`,
/// `nn <= j`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn merge_step(
    p: &[u64],
    n: &[u64],
    g: &mut [u64],
    w: &mut [u64],
    i: &mut usize,
    j: &mut usize,
    ng: &mut usize,
    nn: &mut usize,
) {
    debug_assert!(*i < p.len() && *j < n.len() && *ng < g.len() && *nn < w.len());
    // SAFETY: the bounds are the callers' invariants, checked above in
    // debug builds (see merge_diff)
    let (x, y) = unsafe { (*p.get_unchecked(*i), *n.get_unchecked(*j)) };
    unsafe {
        *g.get_unchecked_mut(*ng) = x;
        *w.get_unchecked_mut(*nn) = y;
    }
    *ng += usize::from(x < y);
    *nn += usize::from(y < x);
    *i += usize::from(x <= y);
    *j += usize::from(y <= x);
}

/// The keys only `pk` has to `gone[..ng]` and those only `nk` has to
/// `new[..nn]`; returns `(ng, nn)`. Both are sorted, without a key twice,
/// and end with [`KEY_END`] (which is not a key). `gone` and `new` need
/// room for `pk.len() + 1` and `nk.len() + 1` keys (every slot is written
/// before it is read: no clearing).
///
/// Each step of a merge waits for the loads the previous one chose, so two
/// halves (split at `pk`'s middle key `m`) are merged side by side. No
/// step needs a bounds check: in the first half, `m` stops `pk` (every
/// key of `nk` there is below it) and the first key of `nk`'s second half
/// stops `nk` (it is at least `m`, above every key of `pk` there); the
/// second half runs to the two [`KEY_END`]s.
fn merge_diff(pk: &[u64], nk: &[u64], gone: &mut [u64], new: &mut [u64]) -> (usize, usize) {
    assert!(pk.last() == Some(&KEY_END) && nk.last() == Some(&KEY_END));
    assert!(gone.len() > pk.len() && new.len() > nk.len());
    // the first half: pk[..h] and nk[..hb], stopped by pk[h] and nk[hb]
    let h = (pk.len() - 1) / 2;
    let m = pk[h];
    let hb = nk.partition_point(|&k| k < m);
    debug_assert!(hb < nk.len());
    let (ga, gb) = gone.split_at_mut(h + 1);
    let (wa, wb) = new.split_at_mut(hb + 1);
    let (pb, nb) = (&pk[h..], &nk[hb..]);
    let (mut i1, mut j1, mut a1, mut b1) = (0, 0, 0, 0);
    let (mut i2, mut j2, mut a2, mut b2) = (0, 0, 0, 0);
    let (ep, en) = (pb.len() - 1, nb.len() - 1);
    while (i1 != h || j1 != hb) && (i2 != ep || j2 != en) {
        merge_step(pk, nk, ga, wa, &mut i1, &mut j1, &mut a1, &mut b1);
        merge_step(pb, nb, gb, wb, &mut i2, &mut j2, &mut a2, &mut b2);
    }
    while i1 != h || j1 != hb {
        merge_step(pk, nk, ga, wa, &mut i1, &mut j1, &mut a1, &mut b1);
    }
    while i2 != ep || j2 != en {
        merge_step(pb, nb, gb, wb, &mut i2, &mut j2, &mut a2, &mut b2);
    }
    // (the stoppers were written at a1 and b1 and not kept)
    gone.copy_within(h + 1..h + 1 + a2, a1);
    new.copy_within(hb + 1..hb + 1 + b2, b1);
    (a1 + a2, b1 + b2)
}

/// Buffers of an update, kept per thread between calls (an update of a
/// small change should not pay for allocating them).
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

thread_local! {
    static BUFS: std::cell::RefCell<Bufs> = std::cell::RefCell::new(Bufs::default());
    /// The walk this thread's updater last returned (node ids, NIL for a
    /// travel) and the [`Graph::serial`] of its graph (0: none).
    static ISSUED: std::cell::RefCell<(u64, Vec<NodeId>)> = const { std::cell::RefCell::new((0, Vec::new())) };
}

/// Records `steps` as the walk the updater may trust for `g` (call only
/// with walks that passed every guarantee for it): when it comes back as
/// the previous layer's walk, it is known to be a valid double tracing of
/// `g` without U-turns but forced ones, and the updater need not check its
/// steps, only that they are these. One walk per thread, the last one, in
/// a buffer that is reused: a walk through a node with id NIL (the
/// copy's mark for a travel) is not recorded.
pub(crate) fn issue(g: &Graph, steps: &[Step]) {
    ISSUED.with(|c| {
        let mut c = c.borrow_mut();
        let (serial, ids) = &mut *c;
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
    })
}

/// The recorded walk, if it was recorded for `g` and has `len` steps (the
/// record is taken: [`give_back`] returns its buffer).
fn take_issued(g: &Graph, len: usize) -> Option<Vec<NodeId>> {
    ISSUED.with(|c| {
        let mut c = c.borrow_mut();
        if c.0 != 0 && c.0 == g.serial && c.1.len() == len {
            c.0 = 0;
            Some(std::mem::take(&mut c.1))
        } else {
            None
        }
    })
}

/// Returns a taken record's buffer for the next [`issue`].
fn give_back(ids: Vec<NodeId>) {
    ISSUED.with(|c| {
        let mut c = c.borrow_mut();
        if c.1.capacity() < ids.capacity() {
            c.0 = 0;
            c.1 = ids;
        }
    })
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

    /// Step 1: flags the ends of edges only one layer has; returns the new
    /// edges (node pairs of `g`) and the number of vanished ones.
    fn diff(&mut self, prev: &Graph, added: &mut Vec<[u32; 2]>) -> usize {
        let (pk, nk) = (&prev.keys[..], &self.g.keys[..]);
        added.clear();
        // the merge, without branches on the keys: each step writes both
        // keys and keeps the one that is missing on the other side
        let mut gone = std::mem::take(&mut self.b.gone);
        let mut new = std::mem::take(&mut self.b.new);
        // (every slot is written before it is read: no clearing)
        if gone.len() <= pk.len() {
            gone.resize(pk.len() + 1, 0);
        }
        if new.len() <= nk.len() {
            new.resize(nk.len() + 1, 0);
        }
        let (ng, nn) = merge_diff(pk, nk, &mut gone, &mut new);
        let g = self.g;
        let n = g.node_count();
        let half = n / 2;
        // the flags, without branches on them: `loc` gets the next splice
        // number where it has none, `node` is written at every flag and
        // kept only where it was new (room for every node, and one more)
        let mut node = std::mem::take(&mut self.b.node);
        node.clear();
        node.resize(n + 1, 0);
        let mut absent = std::mem::take(&mut self.b.absent);
        absent.clear();
        absent.resize(2 * ng + 1, 0);
        let (mut len, mut nabs, mut removed) = (0usize, 0usize, 0usize);
        {
            let loc = &mut self.b.loc[..];
            let (node, absent) = (&mut node[..], &mut absent[..]);
            let ix = g.lookup();
            let idx = |id: NodeId| ix.get(id);
            let mut flag = |v: u32, len: &mut usize| {
                let l = &mut loc[v as usize];
                let fresh = *l == NIL;
                *l = if fresh { *len as u32 } else { *l };
                node[*len] = v;
                *len += usize::from(fresh);
            };
            for &x in &gone[..ng] {
                for id in [(x >> 32) as NodeId, x as NodeId] {
                    let v = idx(id);
                    if v != NIL {
                        flag(v, &mut len);
                    } else {
                        absent[nabs] = id;
                        nabs += 1;
                    }
                }
                removed += 1;
                if len > half {
                    break;
                }
            }
            for &y in &new[..nn] {
                if len > half {
                    // the layer will be planned afresh: the rest does not matter
                    break;
                }
                let (p, q) = (idx((y >> 32) as NodeId), idx(y as NodeId));
                if p != NIL && q != NIL {
                    flag(p, &mut len);
                    flag(q, &mut len);
                    added.push([p, q]);
                }
            }
        }
        node.truncate(len);
        absent.truncate(nabs);
        self.b.node = node;
        self.b.absent = absent;
        self.b.gone = gone;
        self.b.new = new;
        removed
    }

    /// Step 2: one pass over the previous walk. Returns false when it cut
    /// at a node that was not a splice node yet (which is now one): the
    /// pass must then be run again.
    fn cut(&mut self, used: &mut [u8]) -> bool {
        self.b.runs.clear();
        self.b.closed.clear();
        self.kept_steps = 0;
        if !self.trusted {
            used.fill(0);
        }
        let mut complete = true;
        let steps = self.steps;
        let mut p = 0usize;
        while p < steps.len() {
            let lo = p;
            while p < steps.len() && matches!(steps[p], Step::Node(_)) {
                p += 1;
            }
            let hi = p;
            p += 1;
            if hi > lo {
                complete &= self.cut_segment(lo as u32, hi as u32, used);
            }
        }
        complete
    }

    fn cut_segment(&mut self, lo: u32, hi: u32, used: &mut [u8]) -> bool {
        let g = self.g;
        let steps = self.steps;
        let mut complete = true;
        let first_run = self.b.runs.len();
        let idx = |q: u32| g.index_of(id_at(steps, q)).unwrap_or(NIL);
        // run being built: from position rs; `has` = it has a step
        let mut rs = lo;
        let mut has = false;
        let (mut v2, mut v1) = (NIL, idx(lo)); // nodes at q-2, q-1
        let mut first_kept = false;
        let mut last_kept = false;
        for q in lo + 1..hi {
            let v = idx(q);
            let kept = if self.trusted {
                v1 != NIL
                    && v != NIL
                    && (self.b.loc[v1 as usize] == NIL
                        || self.b.loc[v as usize] == NIL
                        || g.edge_between(v1, v).is_some())
            } else {
                let e = if v1 != NIL && v != NIL {
                    g.edge_between(v1, v)
                } else {
                    None
                };
                match e {
                    Some(e) if used[e as usize] < 2 => {
                        used[e as usize] += 1;
                        true
                    }
                    _ => false,
                }
            };
            if q == lo + 1 {
                first_kept = kept;
            }
            if q + 1 == hi {
                last_kept = kept;
            }
            if kept {
                // the pairing at q-1 (between the steps into and out of it)
                if has && (self.b.loc[v1 as usize] != NIL || (v2 == v && g.deg(v1) > 1)) {
                    self.push_run(rs, q - 1);
                    rs = q - 1;
                }
                has = true;
                self.kept_steps += 1;
            } else {
                if has {
                    self.push_run(rs, q - 1);
                }
                rs = q;
                has = false;
            }
            v2 = v1;
            v1 = v;
        }
        if has {
            self.push_run(rs, hi - 1);
        }
        let emitted_any = self.b.runs.len() > first_run;
        // the closing pairing of a closed segment, at its first node
        let v0 = idx(lo);
        let closed_seg = hi - lo >= 3 && id_at(steps, lo) == id_at(steps, hi - 1) && v0 != NIL;
        if closed_seg && first_kept && last_kept && emitted_any {
            let u_turn = idx(lo + 1) == idx(hi - 2) && g.deg(v0) > 1;
            if self.b.loc[v0 as usize] == NIL && !u_turn {
                let last = self.b.runs.len() - 1;
                if last == first_run {
                    // nothing cut: the whole closed segment is kept
                    self.b.runs.pop();
                    self.b.closed.push((lo, hi));
                    return true;
                }
                // the last run continues into the first
                let tail = self.b.runs.pop().expect("last run");
                let head = &mut self.b.runs[first_run];
                debug_assert_eq!(head.a.0, lo);
                let b = Some(head.a);
                *head = Run {
                    a: tail.a,
                    b,
                    s: tail.s,
                    t: head.t,
                    second: tail.second,
                    penult: head.penult,
                };
            }
        }
        // every run end must be a splice node
        for r in &self.b.runs[first_run..] {
            if r.s == NIL || r.t == NIL {
                complete = false;
            }
        }
        if !complete {
            let ends: Vec<(u32, u32)> = self.b.runs[first_run..]
                .iter()
                .map(|r| (r.a.0, r.b.map_or(r.a.1, |b| b.1)))
                .collect();
            for (a, b) in ends {
                for q in [a, b] {
                    let v = idx(q);
                    if v != NIL {
                        self.flag(v);
                    }
                }
            }
        }
        complete
    }

    /// Step 2 for an issued walk: a run is cut only where the walk meets a
    /// changed node (every step from an unchanged node follows an edge both
    /// layers have), and dropped only if it is a single step along a
    /// vanished edge or to a vanished node. One lookup per step. Returns
    /// false if the walk is not as an issued one must be.
    fn cut_trusted(&mut self) -> bool {
        // a walk's own ends may meet in a U-turn (not a motion while they
        // are its ends); such a node is cut like a changed one
        while let Some(v) = self.cut_trusted_once() {
            if v == NIL {
                return false;
            }
            self.flag(v);
        }
        true
    }

    /// One try of [`Splice::cut_trusted`]: None when done, Some(node) when
    /// `node` must be cut too, Some(NIL) when the walk is not as an issued
    /// one must be.
    fn cut_trusted_once(&mut self) -> Option<u32> {
        let Some(bound) = self.g.dense_id_bound() else {
            return Some(NIL);
        };
        let Some(cert) = self.cert.take() else {
            return Some(NIL);
        };
        let mut mark = std::mem::take(&mut self.b.mark);
        mark.clear();
        mark.resize(bound, NIL);
        for (l, &v) in self.b.node.iter().enumerate() {
            mark[self.g.ids[v as usize] as usize] = l as u32;
        }
        for &id in &self.b.absent {
            if let Some(m) = mark.get_mut(id as usize) {
                *m = ABSENT;
            }
        }
        let r = self.cut_trusted_scan(&mark, &cert);
        self.cert = Some(cert);
        self.b.mark = mark;
        r
    }

    fn cut_trusted_scan(&mut self, mark: &[u32], cert: &[NodeId]) -> Option<u32> {
        self.b.runs.clear();
        self.b.closed.clear();
        self.kept_steps = 0;
        let steps = self.steps;
        if cert.len() != steps.len() {
            return Some(NIL);
        }
        let mut specials = std::mem::take(&mut self.b.specials);
        let r = self.cut_trusted_segments(mark, cert, &mut specials);
        self.b.specials = specials;
        r
    }

    fn cut_trusted_segments(
        &mut self,
        mark: &[u32],
        cert: &[NodeId],
        specials: &mut Vec<(u32, u32)>,
    ) -> Option<u32> {
        let steps = self.steps;
        // many changed nodes: the marks are kept without branching on them
        let dense = 16 * self.b.node.len() > self.g.node_count();
        let mut p = 0usize;
        while p < steps.len() {
            let lo = p;
            specials.clear();
            // the one pass: positions of changed or vanished nodes, and
            // that the walk is the issued one
            let mut diff = 0u32;
            if dense {
                // room for every position of the segment, so that the
                // marks are kept without a branch on them
                specials.resize(steps.len() - p + 1, (0, 0));
                // (a local slice, so that its pointer and length stay in
                // registers: stores through the vector would make the
                // loop reload them)
                let slots = &mut specials[..];
                let mut ns = 0;
                let mut q = p;
                for (s, &c) in steps[p..].iter().zip(&cert[p..]) {
                    let Step::Node(id) = *s else { break };
                    diff |= c ^ id;
                    let m = mark.get(id as usize).copied().unwrap_or(ABSENT);
                    // (ns <= q - p < slots.len())
                    slots[ns] = (q as u32, m);
                    ns += usize::from(m != NIL);
                    q += 1;
                }
                p = q;
                specials.truncate(ns);
            } else {
                for (s, &c) in steps[p..].iter().zip(&cert[p..]) {
                    let Step::Node(id) = *s else { break };
                    diff |= c ^ id;
                    let m = mark.get(id as usize).copied().unwrap_or(ABSENT);
                    if m != NIL {
                        specials.push((p as u32, m));
                    }
                    p += 1;
                }
            }
            // (a travel is NIL in the issued copy, which no id of a walk
            // of the updater's is)
            if diff != 0 || cert.get(p).is_some_and(|&c| c != NIL) {
                return Some(NIL);
            }
            let hi = p as u32;
            let lo = lo as u32;
            p += 1;
            if hi - lo < 3 || id_at(steps, lo) != id_at(steps, hi - 1) {
                return Some(NIL);
            }
            let v0 = id_at(steps, lo);
            if id_at(steps, lo + 1) == id_at(steps, hi - 2) && mark.get(v0 as usize) == Some(&NIL) {
                match self.g.index_of(v0) {
                    Some(v) if self.g.deg(v) > 1 => return Some(v),
                    Some(_) => {}
                    None => return Some(NIL),
                }
            }
            // the closing node appears at both ends; count it once
            if specials.last().is_some_and(|&(q, _)| q == hi - 1) {
                specials.pop();
            }
            if specials.is_empty() {
                self.b.closed.push((lo, hi));
                self.kept_steps += (hi - lo - 1) as usize;
                continue;
            }
            let k = specials.len();
            for i in 0..k {
                let (a, ma) = specials[i];
                let (a, b, mb) = if i + 1 < k {
                    let (b, mb) = specials[i + 1];
                    ((a, b), None, mb)
                } else {
                    // around the closing point, to the first special
                    let (f, mf) = specials[0];
                    ((a, hi - 1), (f > lo).then_some((lo, f)), mf)
                };
                let len = (a.1 - a.0) + b.map_or(0, |b| b.1 - b.0);
                if ma == ABSENT || mb == ABSENT {
                    if len == 1 {
                        continue; // a step to or from a vanished node
                    }
                    return Some(NIL);
                }
                if len == 1 {
                    let (x, y) = (self.b.node[ma as usize], self.b.node[mb as usize]);
                    if self.g.edge_between(x, y).is_none() {
                        continue; // a vanished edge
                    }
                }
                let second = id_at(steps, a.0 + 1);
                let penult = match b {
                    Some(b) if b.1 > b.0 => id_at(steps, b.1 - 1),
                    _ => id_at(steps, a.1 - 1),
                };
                self.b.runs.push(Run {
                    a,
                    b,
                    s: ma,
                    t: mb,
                    second,
                    penult,
                });
                self.kept_steps += len as usize;
            }
        }
        None
    }

    fn push_run(&mut self, a: u32, b: u32) {
        let steps = self.steps;
        let ix = |q: u32| self.g.index_of(id_at(steps, q)).unwrap_or(NIL);
        let (va, vb) = (ix(a), ix(b));
        let l = |v: u32| {
            if v == NIL {
                NIL
            } else {
                self.b.loc[v as usize]
            }
        };
        self.b.runs.push(Run {
            a: (a, b),
            b: None,
            s: l(va),
            t: l(vb),
            second: id_at(steps, a + 1),
            penult: id_at(steps, b - 1),
        });
    }

    /// Step 3 (the splice): pairs the edge ends at every splice node and
    /// joins the closed walks that gives into one per connected piece of
    /// the re-planned region; pushes them to `circuits`. Returns false when
    /// the ends do not add up (cannot happen: every traversal at a splice
    /// node ends a run there, every new edge has its two copies).
    ///
    /// An end is one copy of one adjacency entry of a splice node: end
    /// `2a + c` is copy `c` of entry `a` (`g.adj[a]`). Across an end (`link`)
    /// is the end the walk arrives by at the far side of a run, of a new
    /// edge copy or of a chain copy; at the node (`pair`) is the end it
    /// leaves by next. The two pairings are perfect matchings of the ends,
    /// so following them alternately gives closed walks (the loops). Every
    /// node with `d >= 2` neighbours pairs copy 0 of its j-th entry with
    /// copy 1 of entry `j + 1 mod d`: no U-turn. Loops through a common
    /// splice node are then merged along the walk by re-pairing two of its
    /// pairs (the `transitions` module's fact 2: one of the two re-pairings
    /// is U-turn free). No multigraph is built.
    ///
    /// *Chains*: a splice node with two neighbours whose two edges are both
    /// new (both copies to plan; on a sliced mesh the outline between two
    /// wall crossings) is *free*: any U-turn-free walk goes straight
    /// through it. A maximal path of free nodes between two other splice
    /// nodes `x` and `y` is one link with two copies, like a new edge from
    /// `x` to `y`, written node by node when the walk passes: free nodes
    /// have no ends, no pairing and no merging. Two loops through a chain
    /// both pass `x`, where they are merged. A cycle of free nodes is a
    /// whole island: it is walked twice round.
    fn pair_ends(&mut self, circuits: &mut Vec<Circuit>, merges: &mut usize) -> bool {
        let g = self.g;
        let b = &mut self.b;
        // (leg numbers: runs `2k`/`2k + 1`, chains the same with CHAIN set)
        if b.runs.len() >= (CHAIN >> 1) as usize || b.h_phys.len() >= (CHAIN >> 1) as usize {
            return false;
        }
        let ns = b.node.len();
        b.scanned.clear();
        b.scanned.resize(ns, false);
        // free nodes: two neighbours, both edges new with both copies
        b.free.clear();
        b.free.resize(ns, 0);
        for (&[p, q], &rem) in b.h_phys.iter().zip(&b.h_rem) {
            let (lp, lq) = (b.loc[p as usize], b.loc[q as usize]);
            if lp == NIL || lq == NIL {
                return false;
            }
            if rem == 2 {
                b.free[lp as usize] = b.free[lp as usize].saturating_add(1);
                b.free[lq as usize] = b.free[lq as usize].saturating_add(1);
            }
        }
        // the other splice nodes' ends, numbered node after node: node l's
        // entry a (of g.adj) is local entry `a + shift[l]`, its copy c the
        // end `2 (a + shift[l]) + c`
        b.jn.clear();
        b.shift.clear();
        b.shift.resize(ns, 0);
        let mut nent = 0u32;
        for (l, &v) in b.node.iter().enumerate() {
            if b.free[l] == 2 && g.deg(v) == 2 {
                b.free[l] = FREE;
            } else {
                b.free[l] = 0;
                b.jn.push(l as u32);
                b.shift[l] = nent.wrapping_sub(g.adj_start[v as usize]);
                nent += g.deg(v) as u32;
            }
        }
        let nends = 2 * nent as usize;
        b.ecnt.clear();
        b.ecnt.resize(nent as usize, 0);
        for a in [
            &mut b.elink,
            &mut b.eleg,
            &mut b.epair,
            &mut b.elab,
            &mut b.efar,
        ] {
            if a.len() < nends {
                a.resize(nends, NIL);
            }
        }
        // the next free copy of entry `a` of splice node `l` (towards `w`)
        fn take(b: &mut Bufs, l: u32, a: usize, w: u32) -> Option<usize> {
            let k = (a as u32).wrapping_add(*b.shift.get(l as usize)?) as usize;
            let c = *b.ecnt.get(k)?;
            if c >= 2 {
                return None;
            }
            b.ecnt[k] = c + 1;
            let e = 2 * k + c as usize;
            b.efar[e] = w;
            Some(e)
        }
        // the entry of `v` towards the node with id `w`
        let range = |v: u32| {
            (
                g.adj_start[v as usize] as usize,
                g.adj_start[v as usize + 1] as usize,
            )
        };
        let ix = g.lookup();
        let entry = |v: u32, w: NodeId| -> Option<(usize, u32)> {
            let wi = Some(ix.get(w)).filter(|&x| x != NIL)?;
            let (lo, hi) = range(v);
            (lo..hi).find(|&a| g.adj[a].0 == wi).map(|a| (a, wi))
        };
        for k in 0..b.runs.len() {
            let r = b.runs[k];
            let (Some(&s), Some(&t)) = (b.node.get(r.s as usize), b.node.get(r.t as usize)) else {
                return false;
            };
            if b.free[r.s as usize] != 0 || b.free[r.t as usize] != 0 {
                return false;
            }
            let Some(es) = entry(s, r.second).and_then(|(a, w)| take(b, r.s, a, w)) else {
                return false;
            };
            let Some(et) = entry(t, r.penult).and_then(|(a, w)| take(b, r.t, a, w)) else {
                return false;
            };
            b.elink[es] = et as u32;
            b.elink[et] = es as u32;
            b.eleg[es] = (k as u32) << 1;
            b.eleg[et] = ((k as u32) << 1) | 1;
        }
        b.chains.clear();
        b.chain_steps.clear();
        let ids = &g.ids;
        for h in 0..b.h_phys.len() {
            let ([p, q], rem) = (b.h_phys[h], b.h_rem[h]);
            let (lp, lq) = (b.loc[p as usize], b.loc[q as usize]);
            let (fp, fq) = (b.free[lp as usize] != 0, b.free[lq as usize] != 0);
            if fp && fq {
                continue; // inside a chain
            }
            let (lo, hi) = range(p);
            let Some(ap) = (lo..hi).find(|&a| g.adj[a].0 == q) else {
                return false;
            };
            if !fp && !fq {
                let aq = g.twin[ap] as usize;
                for _ in 0..rem {
                    let (Some(ep), Some(eq)) = (take(b, lp, ap, q), take(b, lq, aq, p)) else {
                        return false;
                    };
                    b.elink[ep] = eq as u32;
                    b.elink[eq] = ep as u32;
                    b.eleg[ep] = NIL;
                    b.eleg[eq] = NIL;
                }
                continue;
            }
            // a chain from the splice node x through free nodes
            let (lx, ax, first) = if fq {
                (lp, ap, q)
            } else {
                (lq, g.twin[ap] as usize, p)
            };
            if b.free[b.loc[first as usize] as usize] != FREE {
                continue; // found from its other end
            }
            let lo_steps = b.chain_steps.len() as u32;
            let mut cur = first;
            let mut a_in = g.twin[ax] as usize; // cur's entry back
            let (ly, ay, last) = loop {
                let lc = b.loc[cur as usize] as usize;
                b.free[lc] = VISITED;
                b.chain_steps.push(Step::Node(ids[cur as usize]));
                let s0 = g.adj_start[cur as usize] as usize;
                let a_out = if a_in == s0 { s0 + 1 } else { s0 };
                let nx = g.adj[a_out].0;
                let a_back = g.twin[a_out] as usize;
                let ln = b.loc[nx as usize];
                if ln == NIL {
                    return false;
                }
                match b.free[ln as usize] {
                    FREE => {
                        cur = nx;
                        a_in = a_back;
                    }
                    0 => break (ln, a_back, cur),
                    _ => return false, // (a free node twice: cannot be)
                }
            };
            let k = b.chains.len() as u32;
            b.chains.push(Chain {
                lo: lo_steps,
                hi: b.chain_steps.len() as u32,
                x: lx,
                y: ly,
            });
            for _ in 0..2 {
                let (Some(ex), Some(ey)) = (take(b, lx, ax, first), take(b, ly, ay, last)) else {
                    return false;
                };
                b.elink[ex] = ey as u32;
                b.elink[ey] = ex as u32;
                b.eleg[ex] = CHAIN | (k << 1);
                b.eleg[ey] = CHAIN | (k << 1) | 1;
            }
        }
        // cycles of free nodes (whole islands): twice round
        for l in 0..ns {
            if b.free[l] != FREE {
                continue;
            }
            let v0 = b.node[l];
            let mut round: Vec<Step> = Vec::new();
            let mut cur = v0;
            let mut a_in = g.adj_start[v0 as usize] as usize;
            loop {
                let lc = b.loc[cur as usize] as usize;
                if b.free[lc] != FREE {
                    return false;
                }
                b.free[lc] = VISITED;
                round.push(Step::Node(ids[cur as usize]));
                let s0 = g.adj_start[cur as usize] as usize;
                let a_out = if a_in == s0 { s0 + 1 } else { s0 };
                let nx = g.adj[a_out].0;
                a_in = g.twin[a_out] as usize;
                if nx == v0 {
                    break;
                }
                if b.loc[nx as usize] == NIL {
                    return false;
                }
                cur = nx;
            }
            let mut out = Vec::with_capacity(2 * round.len() + 1);
            out.extend_from_slice(&round);
            out.extend_from_slice(&round);
            out.push(round[0]);
            circuits.push(Circuit::Ids(out, 0));
        }
        // every end taken once (then `link` is a perfect matching), and
        // the pairing at each node: local entries lo..hi
        if b.ecnt.iter().any(|&c| c != 2) {
            return false;
        }
        b.elab[..nends].fill(0);
        let lrange = |b: &Bufs, l: u32| {
            let v = b.node[l as usize] as usize;
            let lo = g.adj_start[v].wrapping_add(b.shift[l as usize]) as usize;
            (lo, lo + g.deg(v as u32))
        };
        for &l in &b.jn {
            let (lo, hi) = lrange(b, l);
            if hi - lo == 1 {
                // a leaf: the forced U-turn
                b.epair[2 * lo] = (2 * lo + 1) as u32;
                b.epair[2 * lo + 1] = (2 * lo) as u32;
            } else {
                for a in lo..hi {
                    let a2 = if a + 1 == hi { lo } else { a + 1 };
                    b.epair[2 * a] = (2 * a2 + 1) as u32;
                    b.epair[2 * a2 + 1] = (2 * a) as u32;
                }
            }
        }
        // marks the loop through end `z` as part of the walk being written
        fn claim(b: &mut Bufs, z: usize) {
            let mut t = z;
            loop {
                b.elab[t] = 1;
                let u = b.elink[t] as usize;
                b.elab[u] = 1;
                t = b.epair[u] as usize;
                if t == z {
                    break;
                }
            }
        }
        // at splice node `l`, reached by end `y` of the walk: every other
        // loop through it is merged into the walk by re-pairing one of its
        // pairs with y's (so the walk's part already written stays as it
        // is)
        let scan = |b: &mut Bufs, l: u32, y: usize, merges: &mut usize| {
            b.scanned[l as usize] = true;
            let (lo, hi) = lrange(b, l);
            for z in 2 * lo..2 * hi {
                if b.elab[z] != 0 {
                    continue;
                }
                claim(b, z);
                *merges += 1;
                let y2 = b.epair[y] as usize;
                let z2 = b.epair[z] as usize;
                let far = |e: usize| b.efar[e];
                let (p1, p2) = if far(y) != far(z) && far(y2) != far(z2) {
                    ((y, z), (y2, z2))
                } else {
                    ((y, z2), (y2, z))
                };
                for (u, x) in [p1, p2] {
                    b.epair[u] = x as u32;
                    b.epair[x] = u as u32;
                }
            }
        };
        let steps = self.steps;
        let b = &mut self.b;
        let jn = std::mem::take(&mut b.jn);
        for &l0 in &jn {
            let v0 = b.node[l0 as usize];
            let (lo, hi) = lrange(b, l0);
            for e in 2 * lo..2 * hi {
                if b.elab[e] != 0 {
                    continue;
                }
                // a new closed walk, from end e
                claim(b, e);
                scan(b, l0, e, merges);
                let mut out = Vec::with_capacity(2 * g.edge_count() + 1);
                out.push(Step::Node(ids[v0 as usize]));
                let mut x = e;
                loop {
                    let leg = b.eleg[x];
                    // the splice number of the node arrived at
                    let lw;
                    if leg == NIL {
                        let w = b.efar[x];
                        lw = b.loc[w as usize];
                        out.push(Step::Node(ids[w as usize]));
                    } else if leg & CHAIN != 0 {
                        let c = &b.chains[((leg & !CHAIN) >> 1) as usize];
                        let part = &b.chain_steps[c.lo as usize..c.hi as usize];
                        if leg & 1 == 0 {
                            out.extend_from_slice(part);
                            lw = c.y;
                        } else {
                            out.extend(part.iter().rev());
                            lw = c.x;
                        }
                        out.push(Step::Node(ids[b.node[lw as usize] as usize]));
                    } else {
                        let r = &b.runs[(leg >> 1) as usize];
                        // positions x.0 + 1 ..= x.1, forwards or backwards
                        let part = |x: (u32, u32)| &steps[x.0 as usize + 1..=x.1 as usize];
                        let back = |x: (u32, u32)| &steps[x.0 as usize..x.1 as usize];
                        if leg & 1 == 0 {
                            out.extend_from_slice(part(r.a));
                            if let Some(rb) = r.b {
                                out.extend_from_slice(part(rb));
                            }
                            lw = r.t;
                        } else {
                            if let Some(rb) = r.b {
                                out.extend(back(rb).iter().rev());
                            }
                            out.extend(back(r.a).iter().rev());
                            lw = r.s;
                        }
                    }
                    let y = b.elink[x] as usize;
                    if !b.scanned[lw as usize] {
                        scan(b, lw, y, merges);
                    }
                    x = b.epair[y] as usize;
                    if x == e {
                        break;
                    }
                }
                circuits.push(Circuit::Ids(out, 0));
            }
        }
        b.jn = jn;
        true
    }
}

/// Updates `prev_walk` (a walk of `prev`, or anything) into a walk of
/// `next` started at the node nearest to `start`, islands nearest-first.
/// Gives the buffers back for the next layer and plans `next` afresh with
/// modified Hierholzer (the same guarantees as a splice).
fn plan_afresh(b: Bufs, next: &Graph, start: Option<Point>) -> Walk {
    BUFS.with(|c| *c.borrow_mut() = b);
    crate::modified_hierholzer::ModifiedHierholzer
        .plan_report(next, start)
        .map(|p| p.walk)
        .unwrap_or_default()
}

pub(crate) fn update(
    prev: &Graph,
    prev_walk: &Walk,
    next: &Graph,
    start: Option<Point>,
) -> (Walk, SpliceStats) {
    let mut st = SpliceStats::default();
    let n = next.node_count();
    let cert = take_issued(prev, prev_walk.steps.len());
    let mut b = BUFS.with(|b| std::mem::take(&mut *b.borrow_mut()));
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
        return (plan_afresh(sp.b, next, start), st);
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
        return (plan_afresh(sp.b, next, start), st);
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
        give_back(c);
    }
    BUFS.with(|b| *b.borrow_mut() = sp.b);
    (walk, st)
}

/// [`Graph::nearest`] (the same node: the nearest to `p` with edges that
/// `ok` accepts, ties to the lowest index), with the distance compared
/// first: `ok` and the degree are only looked at for a node nearer than
/// the best so far.
fn nearest(g: &Graph, p: Point, ok: &dyn Fn(u32) -> bool) -> Option<u32> {
    let mut best = (f64::INFINITY, NIL);
    for (v, q) in g.pos.iter().enumerate() {
        let d = (q.x - p.x) * (q.x - p.x) + (q.y - p.y) * (q.y - p.y);
        if (d < best.0 || (best.1 == NIL && d == best.0)) && g.deg(v as u32) > 0 && ok(v as u32) {
            best = (d, v as u32);
        }
    }
    (best.1 != NIL).then_some(best.1)
}

/// A closed walk of one island, before it is re-started.
enum Circuit {
    /// Its steps (nodes only), and the avoidable U-turns at the splice's
    /// joins.
    Ids(Vec<Step>, usize),
    /// Positions `[lo, hi)` of the previous walk, kept whole.
    Kept(u32, u32),
}

/// Joins the closed circuits into the walk: one per island, nearest-first,
/// each re-started at its node nearest to where the last one ended.
/// Several circuits of one island (they can only meet at unchanged nodes)
/// and circuits with avoidable U-turns are handed to the transition repair.
fn assemble(
    g: &Graph,
    steps_prev: &[Step],
    circuits: Vec<Circuit>,
    start: Option<Point>,
    st: &mut SpliceStats,
) -> Walk {
    let first_start = |p: Option<Point>, ok: &dyn Fn(u32) -> bool| match p {
        Some(p) => nearest(g, p, ok),
        None => (0..g.node_count() as u32).find(|&v| g.deg(v) > 0 && ok(v)),
    };
    let cap = 2 * g.edge_count() + 2 * circuits.len();
    if circuits.len() == 1 {
        let s = match start {
            Some(p) => nearest(g, p, &|_| true),
            None => first_start(None, &|_| true),
        };
        let Some(s) = s else {
            return Walk::default();
        };
        let mut c = circuits.into_iter().next().expect("one circuit");
        if let Circuit::Ids(mut ids, 0) = c {
            // re-started in place (no second copy of the walk)
            let leaf = |x: Step| matches!(x, Step::Node(id) if g.degree(id) == Some(1));
            if let Some(i) = rotation_point(&mut ids, Step::Node(g.ids[s as usize]), leaf) {
                if i > 0 {
                    ids.pop();
                    ids.rotate_left(i);
                    ids.push(ids[0]);
                }
                return Walk { steps: ids };
            }
            c = Circuit::Ids(ids, 0);
        }
        let mut steps = Vec::with_capacity(cap);
        restart(g, steps_prev, c, s, st, &mut steps);
        return Walk { steps };
    }
    // several: group by island
    let mut steps: Vec<Step> = Vec::with_capacity(cap);
    let (comp, ncomp) = islands_of(g, steps_prev, &circuits);
    let comp = &comp[..];
    let mut by_comp: Vec<Vec<Circuit>> = Vec::new();
    by_comp.resize_with(ncomp, Vec::new);
    for c in circuits {
        let first = match &c {
            Circuit::Ids(ids, _) => match ids.first() {
                Some(&Step::Node(id)) => Some(id),
                _ => None,
            },
            Circuit::Kept(lo, _) => Some(id_at(steps_prev, *lo)),
        };
        let Some(v) = first.and_then(|id| g.index_of(id)) else {
            continue;
        };
        by_comp[comp[v as usize] as usize].push(c);
    }
    let mut done = vec![false; ncomp];
    let mut here = start;
    for _ in 0..ncomp {
        let Some(s) = first_start(here, &|v| {
            comp[v as usize] != NIL && !done[comp[v as usize] as usize]
        }) else {
            break;
        };
        let ci = comp[s as usize] as usize;
        done[ci] = true;
        let mut group = std::mem::take(&mut by_comp[ci]);
        let before = steps.len();
        if !steps.is_empty() {
            steps.push(Step::Travel);
        }
        if group.len() == 1 {
            restart(g, steps_prev, group.pop().expect("one"), s, st, &mut steps);
        } else {
            st.repaired = true;
            let idx: Vec<Vec<u32>> = group
                .into_iter()
                .map(|c| to_idx(g, &circuit_ids(steps_prev, c).0))
                .collect();
            let pieces: Vec<(&[u32], bool)> = idx.iter().map(|p| (p.as_slice(), true)).collect();
            let fallback: Vec<u32> = idx.concat();
            let seq = repaired(&pieces, s, g.node_count(), &fallback);
            steps.extend(seq.into_iter().map(|v| Step::Node(g.ids[v as usize])));
        }
        if steps.len() < before + 3 {
            steps.truncate(before);
            continue;
        }
        if let Some(&Step::Node(last)) = steps.last() {
            here = g.position(last);
        }
    }
    Walk { steps }
}

/// The islands of `g` from the circuits, which traverse every edge: a
/// node's island number (NIL for a node without edges) and their count.
/// Circuits that share a node are in one island, and circuits of one
/// island share nodes (every edge of it is in one of them), so this is
/// [`Graph::components`] up to the numbering, for one pass over the
/// circuits' steps instead of a search of the graph.
fn islands_of(g: &Graph, steps_prev: &[Step], circuits: &[Circuit]) -> (Vec<u32>, usize) {
    let n = g.node_count();
    let mut owner = vec![NIL; n];
    // union-find over the circuits
    let mut up: Vec<u32> = (0..circuits.len() as u32).collect();
    fn root(up: &mut [u32], mut c: u32) -> u32 {
        while up[c as usize] != c {
            let p = up[c as usize];
            up[c as usize] = up[p as usize];
            c = p;
        }
        c
    }
    let ix = g.lookup();
    for (ci, c) in circuits.iter().enumerate() {
        let part: &[Step] = match c {
            Circuit::Ids(ids, _) => ids,
            Circuit::Kept(lo, hi) => &steps_prev[*lo as usize..*hi as usize],
        };
        let ci = ci as u32;
        for st in part {
            let Step::Node(id) = *st else { continue };
            let v = ix.get(id);
            if v == NIL {
                continue;
            }
            let o = owner[v as usize];
            if o == NIL {
                owner[v as usize] = ci;
            } else if o != ci {
                let (a, b) = (root(&mut up, o), root(&mut up, ci));
                up[a.max(b) as usize] = a.min(b);
            }
        }
    }
    // islands numbered in the order of their first circuit
    let mut label = vec![NIL; circuits.len()];
    let mut count = 0u32;
    for c in 0..circuits.len() as u32 {
        let r = root(&mut up, c) as usize;
        if label[r] == NIL {
            label[r] = count;
            count += 1;
        }
        label[c as usize] = label[r];
    }
    for o in owner.iter_mut() {
        if *o != NIL {
            *o = label[*o as usize];
        }
    }
    (owner, count as usize)
}

fn circuit_ids(steps_prev: &[Step], c: Circuit) -> (Vec<Step>, usize) {
    match c {
        Circuit::Ids(ids, u) => (ids, u),
        Circuit::Kept(lo, hi) => (steps_prev[lo as usize..hi as usize].to_vec(), 0),
    }
}

fn to_idx(g: &Graph, c: &[Step]) -> Vec<u32> {
    c.iter()
        .map(|s| match *s {
            Step::Node(id) => g.index_of(id).unwrap_or(0),
            Step::Travel => 0,
        })
        .collect()
}

/// Appends one island's circuit re-started at node `s` (internal index),
/// repaired if it has avoidable U-turns.
fn restart(
    g: &Graph,
    steps_prev: &[Step],
    c: Circuit,
    s: u32,
    st: &mut SpliceStats,
    out: &mut Vec<Step>,
) {
    let sid = g.ids[s as usize];
    let leaf = |id: NodeId| g.degree(id) == Some(1);
    if let Circuit::Kept(lo, hi) = c {
        let seg = &steps_prev[lo as usize..hi as usize];
        let n = seg.len();
        let at = |i: usize| match seg[i] {
            Step::Node(id) => id,
            Step::Travel => NIL,
        };
        if at(0) == sid {
            out.extend_from_slice(seg);
            return;
        }
        if at(1) != at(n - 2) || leaf(at(0)) {
            if let Some(i) = seg.iter().position(|&x| x == Step::Node(sid)) {
                out.extend_from_slice(&seg[i..]);
                out.extend_from_slice(&seg[1..=i]);
                return;
            }
        }
    }
    let (mut ids, uturns) = circuit_ids(steps_prev, c);
    if uturns == 0 {
        let leaf_step = |x: Step| matches!(x, Step::Node(id) if leaf(id));
        if let Some(i) = rotation_point(&mut ids, Step::Node(sid), leaf_step) {
            out.extend_from_slice(&ids[i..]);
            out.extend_from_slice(&ids[1..=i]);
            return;
        }
    }
    st.repaired = true;
    let idx = to_idx(g, &ids);
    let seq = finish(idx, s, g.node_count(), |v| g.deg(v) == 1);
    out.extend(seq.into_iter().map(|v| Step::Node(g.ids[v as usize])));
}

#[cfg(test)]
mod tests {
    use crate::generate::{disc_grid, grid};
    use crate::proposed::Proposed;
    use crate::{by_name, metrics, validate, Graph, LayerUpdater, NodeId, Point, Traversal, Walk};

    fn check(next: &Graph, w: &Walk) {
        validate(next, w).unwrap();
        let m = metrics(next, w);
        assert_eq!(m.fast_travels, next.component_count().saturating_sub(1));
        assert_eq!(m.u_turns, 0);
    }

    /// `g` without the edges for which `drop` holds.
    fn without(g: &Graph, drop: impl Fn(Point, Point) -> bool) -> Graph {
        let pos = |id: NodeId| g.position(id).unwrap();
        Graph::new(g.nodes(), g.edges().filter(|&(a, b)| !drop(pos(a), pos(b)))).unwrap()
    }

    #[test]
    fn only_the_boundary_ring_changes() {
        // a sliced sphere's two layers: the square cells inside are the
        // same, the circle and the cells it cuts change
        let (l0, l1) = (disc_grid(22, 8.0), disc_grid(22, 7.7));
        let w0 = Proposed.plan(&l0, None).unwrap();
        let (p, st) = Proposed
            .update_report(&l0, &w0, &l1, l0.position(w0.last().unwrap()))
            .unwrap();
        check(&l1, &p.walk);
        assert!(st.trusted && !st.repaired);
        assert!(
            st.changed_nodes > 0 && st.changed_nodes * 4 < l1.node_count(),
            "{st:?} of {}",
            l1.node_count()
        );
        assert!(st.reused_steps * 10 > 2 * l1.edge_count() * 7, "{st:?}");
        // and back again
        let (p2, st2) = Proposed.update_report(&l1, &p.walk, &l0, None).unwrap();
        check(&l0, &p2.walk);
        assert!(st2.trusted);
    }

    /// A 3 x 3 grid with every outer edge subdivided into `k` nodes, the
    /// ones on the side y = 0 numbered from `bottom`.
    fn outlined(k: u32, bottom: NodeId) -> Graph {
        let g = grid(3);
        let mut nodes: Vec<(NodeId, Point)> = g.nodes().collect();
        let mut edges = Vec::new();
        let mut other = 500;
        for (a, b) in g.edges() {
            let (pa, pb) = (g.position(a).unwrap(), g.position(b).unwrap());
            let on = |c: f64| c == 0.0 || c == 3.0;
            let outer = (pa.x == pb.x && on(pa.x)) || (pa.y == pb.y && on(pa.y));
            if !outer {
                edges.push((a, b));
                continue;
            }
            let mut p = a;
            for i in 0..k {
                let t = f64::from(i + 1) / f64::from(k + 1);
                let id = if pa.y == 0.0 && pb.y == 0.0 {
                    bottom + 10 * (pa.x.min(pb.x) as u32) + i
                } else {
                    other += 1;
                    other
                };
                nodes.push((
                    id,
                    Point::new(pa.x + t * (pb.x - pa.x), pa.y + t * (pb.y - pa.y)),
                ));
                edges.push((p, id));
                p = id;
            }
            edges.push((p, b));
        }
        Graph::new(nodes, edges).unwrap()
    }

    #[test]
    fn a_changed_outline_chain_is_spliced_as_one_node() {
        // the bottom side's outline nodes all get new ids: with the corner
        // (two neighbours too) they form one chain of changed nodes from
        // the wall at x = 1 round to the wall at y = 1, and two more
        let (l0, l1) = (outlined(4, 100), outlined(4, 200));
        let w0 = Proposed.plan(&l0, None).unwrap();
        let (p, st) = Proposed
            .update_report(&l0, &w0, &l1, l0.position(w0.last().unwrap()))
            .unwrap();
        check(&l1, &p.walk);
        assert!(st.trusted && !st.repaired && !st.replanned, "{st:?}");
        assert!(st.two_neighbour >= 8, "{st:?}");
        // the 3 x 4 new nodes of the bottom side are free: three chains
        // between the corners and the walls at x = 1 and x = 2
        assert_eq!(st.chained, 12, "{st:?}");
        let common = l1.edges().filter(|&(a, b)| l0.has_edge(a, b)).count();
        assert_eq!(st.reused_steps, 2 * common);
        // every new node's two passes go straight through
        for w in p.walk.steps.windows(3) {
            assert_ne!(w[0], w[2]);
        }
    }

    #[test]
    fn the_pairing_merges_its_loops_into_one_walk() {
        // a 10 x 10 grid whose middle 4 x 4 block of nodes is renamed: every
        // node there and its neighbours outside are splice nodes, and the
        // first pairing (neighbour j's copy 0 with neighbour j + 1's copy
        // 1) gives many small loops, which the scan must merge into one
        // closed walk without a U-turn
        let g = grid(10);
        let inner = |p: Point| (2.5..=6.5).contains(&p.x) && (2.5..=6.5).contains(&p.y);
        let f = |id: NodeId| {
            if inner(g.position(id).unwrap()) {
                id + 1000
            } else {
                id
            }
        };
        let next = Graph::new(
            g.nodes().map(|(id, p)| (f(id), p)),
            g.edges().map(|(a, b)| (f(a), f(b))),
        )
        .unwrap();
        let w0 = Proposed.plan(&g, None).unwrap();
        let (p, st) = Proposed.update_report(&g, &w0, &next, None).unwrap();
        check(&next, &p.walk);
        assert!(st.trusted && !st.replanned && !st.repaired, "{st:?}");
        assert!(st.merges >= 5, "{st:?}");
        // one closed walk of the one island: no travel
        assert!(!p.walk.steps.contains(&crate::Step::Travel));
        let common = next.edges().filter(|&(a, b)| g.has_edge(a, b)).count();
        assert_eq!(st.reused_steps, 2 * common);
    }

    #[test]
    fn nearest_is_the_graphs() {
        // also with isolated nodes and ties (grid points at equal distance)
        let g = grid(5);
        let mut nodes: Vec<(NodeId, Point)> = g.nodes().collect();
        nodes.push((900, Point::new(2.5, 2.5)));
        nodes.push((901, Point::new(0.0, 0.0)));
        let nodes: Vec<_> = nodes.into_iter().filter(|&(id, _)| id != 0).collect();
        let g = Graph::new(nodes, g.edges().filter(|&(a, b)| a != 0 && b != 0)).unwrap();
        let mut rng = crate::generate::SplitMix64(3);
        for i in 0..200 {
            let p = if i < 50 {
                Point::new(f64::from(i % 7) * 0.5, f64::from(i / 7) * 0.5)
            } else {
                Point::new(rng.next_f64() * 7.0 - 1.0, rng.next_f64() * 7.0 - 1.0)
            };
            let odd = |v: u32| v % 2 == 1;
            assert_eq!(super::nearest(&g, p, &|_| true), g.nearest_any(p));
            assert_eq!(super::nearest(&g, p, &odd), g.nearest(p, odd));
        }
    }

    #[test]
    fn merge_diff_is_the_set_difference() {
        use proptest::prelude::*;
        let mut runner = proptest::test_runner::TestRunner::default();
        let keys = proptest::collection::btree_set(0u64..200, 0..60);
        runner
            .run(&(keys.clone(), keys), |(a, b)| {
                let (mut pk, mut nk): (Vec<u64>, Vec<u64>) =
                    (a.iter().copied().collect(), b.iter().copied().collect());
                pk.push(super::KEY_END);
                nk.push(super::KEY_END);
                let (mut gone, mut new) = (vec![7; pk.len() + 1], vec![7; nk.len() + 1]);
                let (ng, nn) = super::merge_diff(&pk, &nk, &mut gone, &mut new);
                let want_gone: Vec<u64> = a.difference(&b).copied().collect();
                let want_new: Vec<u64> = b.difference(&a).copied().collect();
                prop_assert_eq!(&gone[..ng], &want_gone[..]);
                prop_assert_eq!(&new[..nn], &want_new[..]);
                Ok(())
            })
            .unwrap();
    }

    #[test]
    fn everything_changes() {
        // the same drawing under other ids: no node is kept
        let g = grid(5);
        let w0 = Proposed.plan(&g, None).unwrap();
        let other = Graph::new(
            g.nodes().map(|(id, p)| (id + 1000, p)),
            g.edges().map(|(a, b)| (a + 1000, b + 1000)),
        )
        .unwrap();
        let (p, st) = Proposed.update_report(&g, &w0, &other, None).unwrap();
        check(&other, &p.walk);
        assert!(2 * st.changed_nodes > other.node_count());
        assert_eq!(st.reused_steps, 0);
        // planned afresh: the walk modified Hierholzer gives
        assert!(st.replanned);
        assert_eq!(
            p.walk,
            crate::modified_hierholzer::ModifiedHierholzer
                .plan(&other, None)
                .unwrap()
        );
        // with half the layer changed it is still spliced (12 renamed
        // nodes and their 6 neighbours of 36)
        let half = Graph::new(
            g.nodes()
                .map(|(id, p)| (if p.x < 1.5 { id + 1000 } else { id }, p)),
            g.edges().map(|(a, b)| {
                let f = |id: NodeId| {
                    if g.position(id).unwrap().x < 1.5 {
                        id + 1000
                    } else {
                        id
                    }
                };
                (f(a), f(b))
            }),
        )
        .unwrap();
        let (p, st) = Proposed.update_report(&g, &w0, &half, None).unwrap();
        check(&half, &p.walk);
        assert!(!st.replanned && st.reused_steps > 0, "{st:?}");
    }

    #[test]
    fn an_island_splits_and_merges() {
        // a 6 x 6 grid cut in two along x = 3 (the edges across x = 2.5..3.5
        // of the row lines removed), and joined again
        let whole = grid(6);
        let cut = without(&whole, |a, b| a.y == b.y && a.x.min(b.x) == 2.0);
        assert_eq!(cut.component_count(), 2);
        let w0 = Proposed.plan(&whole, None).unwrap();
        let (p1, st1) = Proposed.update_report(&whole, &w0, &cut, None).unwrap();
        check(&cut, &p1.walk);
        assert!(st1.trusted && st1.reused_steps > 0);
        assert_eq!(metrics(&cut, &p1.walk).fast_travels, 1);
        let (p2, st2) = Proposed
            .update_report(&cut, &p1.walk, &whole, Some(Point::new(6.0, 6.0)))
            .unwrap();
        check(&whole, &p2.walk);
        assert!(st2.trusted);
        assert_eq!(p2.walk.first(), Some(crate::generate::grid_id(6, 6, 6)));
    }

    #[test]
    fn an_island_appears_and_vanishes() {
        let a = grid(4);
        let (mut nodes, mut edges): (Vec<_>, Vec<_>) = (a.nodes().collect(), a.edges().collect());
        nodes.extend([
            (100, Point::new(10.0, 0.0)),
            (101, Point::new(11.0, 0.0)),
            (102, Point::new(10.5, 1.0)),
        ]);
        edges.extend([(100, 101), (101, 102), (102, 100)]);
        let b = Graph::new(nodes, edges).unwrap();
        let wa = Proposed.plan(&a, None).unwrap();
        let (pb, stb) = Proposed.update_report(&a, &wa, &b, None).unwrap();
        check(&b, &pb.walk);
        assert_eq!(stb.changed_nodes, 3);
        // a cycle of free nodes: the new island is walked twice round
        assert_eq!(stb.chained, 3);
        let tri = |s: &crate::Step| matches!(s, crate::Step::Node(id) if *id >= 100);
        assert_eq!(pb.walk.steps.iter().filter(|s| tri(s)).count(), 7);
        assert_eq!(stb.reused_steps, 2 * a.edge_count());
        let (pa, sta) = Proposed.update_report(&b, &pb.walk, &a, None).unwrap();
        check(&a, &pa.walk);
        assert!(sta.trusted);
        assert_eq!(sta.reused_steps, 2 * a.edge_count());
    }

    /// The islands found from the circuits are the graph's components: on
    /// random graphs of several islands, with the walk's closed segments
    /// (some kept from a previous walk, some as steps) and with one island
    /// in two circuits.
    #[test]
    fn islands_of_circuits_are_the_components() {
        use super::{islands_of, Circuit};
        use crate::Step;
        let same_partition = |g: &Graph, got: &[u32], want: &[u32]| {
            for v in 0..g.node_count() {
                for w in 0..g.node_count() {
                    assert_eq!(got[v] == got[w], want[v] == want[w], "nodes {v} {w}");
                }
                assert_eq!(got[v] == super::NIL, want[v] == super::NIL);
            }
        };
        let mut several = 0;
        for seed in 0..40u32 {
            // two to four random planar islands side by side
            let (mut nodes, mut edges) = (Vec::new(), Vec::new());
            for k in 0..2 + seed % 3 {
                let part = crate::generate::random_planar(
                    3 + (seed + k) as usize % 5,
                    (seed * 7 + k) as u64,
                );
                let shift = 1000 * k;
                nodes.extend(
                    part.nodes()
                        .map(|(id, p)| (id + shift, Point::new(p.x + 100.0 * k as f64, p.y))),
                );
                edges.extend(part.edges().map(|(a, b)| (a + shift, b + shift)));
            }
            let g = Graph::new(nodes, edges).unwrap();
            let w = by_name("modified-hierholzer")
                .unwrap()
                .plan(&g, None)
                .unwrap();
            let segs: Vec<&[Step]> = w.steps.split(|s| *s == Step::Travel).collect();
            // every other segment as positions of the walk, the rest as steps
            let mut circuits = Vec::new();
            let mut lo = 0u32;
            for (k, seg) in segs.iter().enumerate() {
                let hi = lo + seg.len() as u32;
                circuits.push(if k % 2 == 0 {
                    Circuit::Kept(lo, hi)
                } else {
                    Circuit::Ids(seg.to_vec(), 0)
                });
                lo = hi + 1;
            }
            // one island's walk in two pieces sharing its first node
            if let Some(first) = segs.first().filter(|s| s.len() >= 5) {
                let cut = (1..first.len() - 1).find(|&i| first[i] == first[0]);
                if let Some(i) = cut {
                    circuits[0] = Circuit::Ids(first[..=i].to_vec(), 0);
                    circuits.push(Circuit::Ids(first[i..].to_vec(), 0));
                }
            }
            let (got, n) = islands_of(&g, &w.steps, &circuits);
            let (want, m) = g.components();
            assert_eq!(n, m, "seed {seed}");
            same_partition(&g, &got, want);
            several += usize::from(m > 1);
        }
        assert!(several > 30);
    }

    #[test]
    fn other_walks_are_checked() {
        let (l0, l1) = (disc_grid(12, 5.0), disc_grid(12, 4.8));
        // Hierholzer's walk has U-turns; the updater did not issue it
        let h = by_name("hierholzer").unwrap().plan(&l0, None).unwrap();
        assert!(metrics(&l0, &h).u_turns > 0);
        let (p, st) = Proposed.update_report(&l0, &h, &l1, None).unwrap();
        check(&l1, &p.walk);
        assert!(!st.trusted);
        // an issued walk changed afterwards is not trusted either
        let mut w = Proposed.plan(&l0, None).unwrap();
        let n = w.steps.len();
        w.steps[..n - 1].reverse(); // the walk backwards, started one step on
        w.steps[n - 1] = w.steps[0];
        validate(&l0, &w).unwrap();
        let (p, st) = Proposed.update_report(&l0, &w, &l1, None).unwrap();
        check(&l1, &p.walk);
        assert!(!st.trusted);
        // a double tracing of one island in two closed pieces joined by a
        // needless travel is re-joined
        let sq = grid(1);
        let two = Walk::from_segments([vec![0, 1, 3, 2, 0], vec![0, 2, 3, 1, 0]]);
        validate(&sq, &two).unwrap();
        let w = Proposed.update(&sq, &two, &sq, None).unwrap();
        check(&sq, &w);
        assert_eq!(metrics(&sq, &w).fast_travels, 0);
    }
}
