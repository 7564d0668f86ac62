//! The path converter (thesis 3.2, Algorithms 3-4): turns a U-turn-heavy
//! closed walk into a U-turn-free one.
//!
//! Algorithm 3 (path breaker) cuts the walk at every U-turn into subpaths,
//! which are U-turn-free. Algorithm 4 (path generator) sorts them into
//! chains (different ends) and loops (same ends), takes the longest chain
//! (else the longest loop) as the main path, and grows it: first with a
//! chain that fits at one of its ends (reversed if need be: "full
//! reversal"), where a U-turn at the join may be removed by reversing a
//! closed part of the main path that ends there ("partial loop change");
//! else with a loop inserted where it shares a node with the main path,
//! started at that node ("loop change") and reversed if need be, or, when
//! the main path is itself closed, the main path inserted into the loop.
//!
//! Choices where the pseudocode is ambiguous, fixed so that the worked
//! example of section 3.2 comes out exactly as printed (a unit test checks
//! it):
//! - The loop condition "while Chains is not empty and Loops is not empty"
//!   is read as "or" (otherwise the example would stop with chains left).
//! - A chain is tried at the end, then at the beginning, then reversed at
//!   the beginning, then reversed at the end; a U-turn-free placement wins
//!   over one that needs a partial loop change.
//! - A loop is first tried with the (closed) main path inserted into it at
//!   a shared node, then inserted into the main path at the first shared
//!   node of the loop (in loop order) and that node's first occurrence in
//!   the main path; forward before reversed. A loop whose end-to-start join
//!   is a U-turn is not rotated (the text: "no loop change can be made").
//! - The generator can get stuck (pieces left that touch the main path
//!   only where no placement avoids a U-turn, or chains that touch it only
//!   inside). The thesis does not say what then; here the pieces left are
//!   joined by the transition repair of the `transitions` module (src/transitions.rs), which always
//!   succeeds, so the result has no U-turn at any node of degree >= 2.
//!
//! The candidates are found through per-node indexes (chains by end node,
//! loops by the nodes they share with the main path) instead of scanning
//! the lists, which keeps the order of Algorithm 4 while making it close
//! to linear.
//!
//! ```
//! use gcz_traverse::{converter::Converter, generate, metrics, validate, Traversal};
//! let g = generate::grid(4);
//! let w = Converter.plan(&g, None).unwrap(); // Hierholzer, then converted
//! validate(&g, &w).unwrap();
//! assert_eq!(metrics(&g, &w).u_turns, 0);
//! ```

use crate::components::{forced_u_turns, plan_by_component};
use crate::graph::{Graph, NIL};
use crate::walk::u_turns_in;
use crate::{Error, Planned, Point, Traversal, Walk};
use std::collections::BTreeSet;

/// Hierholzer's walk (Algorithm 1), then the converter.
#[derive(Clone, Copy, Debug, Default)]
pub struct Converter;

/// Algorithm 3: cuts a node sequence at every U-turn (a-v-a is cut at v:
/// the first part ends at v, the next starts at v).
pub(crate) fn break_at_u_turns(seq: &[u32]) -> Vec<Vec<u32>> {
    let mut out = Vec::new();
    let mut cur: Vec<u32> = Vec::new();
    for (i, &v) in seq.iter().enumerate() {
        cur.push(v);
        if i >= 1 && i + 1 < seq.len() && seq[i - 1] == seq[i + 1] {
            out.push(std::mem::take(&mut cur));
            cur.push(v);
        }
    }
    if cur.len() >= 2 {
        out.push(cur);
    }
    out
}

/// Result of Algorithm 4: the main path and the pieces it could not take.
pub(crate) struct Generated {
    pub main: Vec<u32>,
    pub left: Vec<Vec<u32>>,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Place {
    EndFwd,
    BeginFwd,
    BeginRev,
    EndRev,
}

struct Main {
    node: Vec<u32>,
    next: Vec<u32>,
    prev: Vec<u32>,
    head: u32,
    tail: u32,
    /// occurrences (entries) of each node, in creation order, as intrusive
    /// lists: first and last entry per node, next occurrence per entry
    occ_first: Vec<u32>,
    occ_last: Vec<u32>,
    occ_next: Vec<u32>,
}

impl Main {
    fn new(seq: &[u32], nodes: usize, capacity: usize) -> Main {
        let n = seq.len();
        let cap = capacity.max(n);
        let mut node = Vec::with_capacity(cap);
        node.extend_from_slice(seq);
        let mut next = Vec::with_capacity(cap);
        next.extend((1..=n as u32).map(|i| if i as usize == n { NIL } else { i }));
        let mut prev = Vec::with_capacity(cap);
        prev.extend((0..n as u32).map(|i| if i == 0 { NIL } else { i - 1 }));
        let mut occ_first = vec![NIL; nodes];
        let mut occ_last = vec![NIL; nodes];
        let mut occ_next = Vec::with_capacity(cap);
        occ_next.resize(n, NIL);
        for (i, &v) in seq.iter().enumerate() {
            let l = occ_last[v as usize];
            if l == NIL {
                occ_first[v as usize] = i as u32;
            } else {
                occ_next[l as usize] = i as u32;
            }
            occ_last[v as usize] = i as u32;
        }
        Main {
            node,
            next,
            prev,
            head: if n == 0 { NIL } else { 0 },
            tail: if n == 0 { NIL } else { n as u32 - 1 },
            occ_first,
            occ_last,
            occ_next,
        }
    }
    fn alloc(&mut self, v: u32) -> u32 {
        let i = self.node.len() as u32;
        self.node.push(v);
        self.next.push(NIL);
        self.prev.push(NIL);
        self.occ_next.push(NIL);
        let l = self.occ_last[v as usize];
        if l == NIL {
            self.occ_first[v as usize] = i;
        } else {
            self.occ_next[l as usize] = i;
        }
        self.occ_last[v as usize] = i;
        i
    }
    fn occurrences(&self, v: u32) -> OccIter<'_> {
        OccIter {
            m: self,
            e: self.occ_first[v as usize],
        }
    }
    fn push_back(&mut self, v: u32) -> u32 {
        let i = self.alloc(v);
        if self.tail == NIL {
            self.head = i;
        } else {
            self.next[self.tail as usize] = i;
            self.prev[i as usize] = self.tail;
        }
        self.tail = i;
        i
    }
    fn push_front(&mut self, v: u32) -> u32 {
        let i = self.alloc(v);
        if self.head == NIL {
            self.tail = i;
        } else {
            self.prev[self.head as usize] = i;
            self.next[i as usize] = self.head;
        }
        self.head = i;
        i
    }
    /// Inserts `seq` (nodes) right after entry `at`.
    fn insert_after(&mut self, at: u32, seq: impl Iterator<Item = u32>) {
        let after = self.next[at as usize];
        let mut last = at;
        for v in seq {
            let i = self.alloc(v);
            self.prev[i as usize] = last;
            self.next[last as usize] = i;
            last = i;
        }
        self.next[last as usize] = after;
        if after == NIL {
            self.tail = last;
        } else {
            self.prev[after as usize] = last;
        }
    }
    fn nd(&self, e: u32) -> u32 {
        if e == NIL {
            NIL
        } else {
            self.node[e as usize]
        }
    }
    fn head_node(&self) -> u32 {
        self.node[self.head as usize]
    }
    fn tail_node(&self) -> u32 {
        self.node[self.tail as usize]
    }
    /// second node and second-to-last node
    fn second(&self) -> u32 {
        self.nd(self.next[self.head as usize])
    }
    fn penult(&self) -> u32 {
        self.nd(self.prev[self.tail as usize])
    }
    fn closed(&self) -> bool {
        self.head != self.tail && self.head_node() == self.tail_node()
    }
    /// Reverses the entries from `a` to `b` (a before or equal b), in
    /// place: every entry's links are swapped, then the ends relinked.
    fn reverse(&mut self, a: u32, b: u32) {
        let before = self.prev[a as usize];
        let after = self.next[b as usize];
        let mut e = a;
        loop {
            let nx = self.next[e as usize];
            std::mem::swap(&mut self.next[e as usize], &mut self.prev[e as usize]);
            if e == b || nx == NIL {
                break;
            }
            e = nx;
        }
        self.next[a as usize] = after;
        self.prev[b as usize] = before;
        if before == NIL {
            self.head = b;
        } else {
            self.next[before as usize] = b;
        }
        if after == NIL {
            self.tail = a;
        } else {
            self.prev[after as usize] = a;
        }
    }
    fn to_vec(&self) -> Vec<u32> {
        let mut out = Vec::with_capacity(self.node.len());
        let mut e = self.head;
        while e != NIL {
            out.push(self.node[e as usize]);
            e = self.next[e as usize];
        }
        out
    }
}

struct OccIter<'a> {
    m: &'a Main,
    e: u32,
}
impl Iterator for OccIter<'_> {
    type Item = u32;
    fn next(&mut self) -> Option<u32> {
        if self.e == NIL {
            return None;
        }
        let e = self.e;
        self.e = self.m.occ_next[e as usize];
        Some(e)
    }
}

/// Compressed per-node lists (CSR).
struct Csr {
    start: Vec<u32>,
    items: Vec<u32>,
}
impl Csr {
    fn build(nodes: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Csr {
        let mut start = vec![0u32; nodes + 1];
        for (v, _) in pairs.clone() {
            start[v as usize + 1] += 1;
        }
        for v in 0..nodes {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; start[nodes] as usize];
        for (v, x) in pairs {
            items[fill[v as usize] as usize] = x;
            fill[v as usize] += 1;
        }
        Csr { start, items }
    }
    fn get(&self, v: u32) -> &[u32] {
        &self.items[self.start[v as usize] as usize..self.start[v as usize + 1] as usize]
    }
}

/// Algorithm 4 (and Algorithm 7, which is the same generator) on U-turn
/// free pieces of one component. `nodes` bounds the node indices. When
/// stuck, the chains left are joined with each other (the text also adds
/// chains to other subpaths: "the first chain, 8-9, can be reversed ... and
/// added to the last chain") and the generator runs again, as long as that
/// joins something.
pub(crate) fn generate(mut pieces: Vec<Vec<u32>>, nodes: usize) -> Generated {
    loop {
        let gen = generate_once(pieces, nodes);
        if gen.left.is_empty() {
            return gen;
        }
        let before = gen.left.len();
        let joined = join_chains(gen.left);
        if joined.len() == before {
            return Generated {
                main: gen.main,
                left: joined,
            };
        }
        pieces = Vec::with_capacity(joined.len() + 1);
        pieces.push(gen.main);
        pieces.extend(joined);
    }
}

fn generate_once(pieces: Vec<Vec<u32>>, nodes: usize) -> Generated {
    let mut pieces: Vec<Vec<u32>> = pieces.into_iter().filter(|p| p.len() >= 2).collect();
    if pieces.len() <= 1 {
        return Generated {
            main: pieces.pop().unwrap_or_default(),
            left: Vec::new(),
        };
    }
    let is_loop = |p: &Vec<u32>| p[0] == p[p.len() - 1];
    let mut chains: Vec<Vec<u32>> = Vec::new();
    let mut loops: Vec<Vec<u32>> = Vec::new();
    for p in pieces {
        if is_loop(&p) {
            loops.push(p);
        } else {
            chains.push(p);
        }
    }
    // longest chain (first of the longest), else longest loop
    let main_seq = if !chains.is_empty() {
        let i = longest(&chains);
        chains.remove(i)
    } else {
        let i = longest(&loops);
        loops.remove(i)
    };
    let mut chain_alive = vec![true; chains.len()];
    let mut loop_alive = vec![true; loops.len()];
    let chain_at = Csr::build(
        nodes,
        chains
            .iter()
            .enumerate()
            .flat_map(|(i, c)| [(c[0], i as u32), (c[c.len() - 1], i as u32)]),
    );
    // (a loop through a node twice is listed twice; harmless)
    let loop_at = Csr::build(
        nodes,
        loops
            .iter()
            .enumerate()
            .flat_map(|(i, l)| l[..l.len() - 1].iter().map(move |&v| (v, i as u32))),
    );
    let total: usize = main_seq.len()
        + chains
            .iter()
            .chain(loops.iter())
            .map(|p| p.len())
            .sum::<usize>();
    let mut m = Main::new(&main_seq, nodes, total);
    let mut touching: BTreeSet<u32> = BTreeSet::new();
    let mut seen = vec![false; nodes];
    let mut mark = |v: u32, touching: &mut BTreeSet<u32>| {
        if !seen[v as usize] {
            seen[v as usize] = true;
            for &l in loop_at.get(v) {
                touching.insert(l);
            }
        }
    };
    for &v in &main_seq {
        mark(v, &mut touching);
    }
    let mut chains_left = chains.len();
    let mut loops_left = loops.len();
    let mut cands: Vec<u32> = Vec::new();
    while chains_left > 0 || loops_left > 0 {
        // chains
        cands.clear();
        cands.extend(
            chain_at
                .get(m.head_node())
                .iter()
                .chain(chain_at.get(m.tail_node()).iter())
                .copied()
                .filter(|&c| chain_alive[c as usize]),
        );
        cands.sort_unstable();
        cands.dedup();
        let mut appended = false;
        for &c in &cands {
            let ch = &chains[c as usize];
            if let Some(added) = place_chain(&mut m, ch) {
                chain_alive[c as usize] = false;
                chains_left -= 1;
                for v in added {
                    mark(v, &mut touching);
                }
                appended = true;
                break;
            }
        }
        if appended {
            continue;
        }
        // loops
        let mut inserted = None;
        let mut dead = Vec::new();
        for &l in touching.iter() {
            if !loop_alive[l as usize] {
                dead.push(l);
                continue;
            }
            if insert_loop(&mut m, &loops[l as usize]) {
                inserted = Some(l);
                break;
            }
        }
        for d in dead {
            touching.remove(&d);
        }
        match inserted {
            Some(l) => {
                loop_alive[l as usize] = false;
                loops_left -= 1;
                touching.remove(&l);
                for &v in &loops[l as usize] {
                    mark(v, &mut touching);
                }
            }
            None => break, // stuck
        }
    }
    let mut left = Vec::new();
    for (i, c) in chains.into_iter().enumerate() {
        if chain_alive[i] {
            left.push(c);
        }
    }
    for (i, l) in loops.into_iter().enumerate() {
        if loop_alive[i] {
            left.push(l);
        }
    }
    Generated {
        main: m.to_vec(),
        left,
    }
}

/// Joins chains end to end where they share an end node and the join is
/// no U-turn; loops are passed through. Fewer pieces come out if any join
/// was made.
fn join_chains(pieces: Vec<Vec<u32>>) -> Vec<Vec<u32>> {
    let (mut chains, loops): (Vec<Vec<u32>>, Vec<Vec<u32>>) =
        pieces.into_iter().partition(|p| p[0] != p[p.len() - 1]);
    let mut alive = vec![true; chains.len()];
    // end node -> chains that end (or ended) there; stale entries are
    // skipped by checking the chain's current ends
    let mut at: std::collections::HashMap<u32, Vec<u32>> = std::collections::HashMap::new();
    for (i, c) in chains.iter().enumerate() {
        at.entry(c[0]).or_default().push(i as u32);
        at.entry(c[c.len() - 1]).or_default().push(i as u32);
    }
    for i in 0..chains.len() {
        if !alive[i] {
            continue;
        }
        while chains[i][0] != chains[i][chains[i].len() - 1] {
            let ends = [chains[i][chains[i].len() - 1], chains[i][0]];
            let mut pick: Option<(usize, u8)> = None;
            'search: for e in ends {
                for &j in at.get(&e).map(|v| v.as_slice()).unwrap_or(&[]) {
                    let j = j as usize;
                    if j == i || !alive[j] {
                        continue;
                    }
                    let (a, b) = (&chains[i], &chains[j]);
                    let (an, bn) = (a.len(), b.len());
                    // i's end to j's start / to j's end (j reversed); j (or j
                    // reversed) before i's start
                    let opts = [
                        a[an - 1] == b[0] && a[an - 2] != b[1],
                        a[an - 1] == b[bn - 1] && a[an - 2] != b[bn - 2],
                        b[bn - 1] == a[0] && b[bn - 2] != a[1],
                        b[0] == a[0] && b[1] != a[1],
                    ];
                    if let Some(k) = opts.iter().position(|&o| o) {
                        pick = Some((j, k as u8));
                        break 'search;
                    }
                }
            }
            let Some((j, k)) = pick else { break };
            let b = std::mem::take(&mut chains[j]);
            alive[j] = false;
            let bn = b.len();
            let a = &mut chains[i];
            match k {
                0 => a.extend_from_slice(&b[1..]),
                1 => a.extend(b[..bn - 1].iter().rev()),
                _ => {
                    let mut nb: Vec<u32> = if k == 2 {
                        b
                    } else {
                        b.into_iter().rev().collect()
                    };
                    nb.extend_from_slice(&a[1..]);
                    *a = nb;
                }
            }
            let (s0, s1) = (a[0], a[a.len() - 1]);
            at.entry(s0).or_default().push(i as u32);
            at.entry(s1).or_default().push(i as u32);
        }
    }
    let mut out: Vec<Vec<u32>> = chains
        .into_iter()
        .zip(alive)
        .filter(|(_, a)| *a)
        .map(|(c, _)| c)
        .collect();
    out.extend(loops);
    out
}

fn longest(v: &[Vec<u32>]) -> usize {
    let mut best = 0;
    for (i, p) in v.iter().enumerate() {
        if p.len() > v[best].len() {
            best = i;
        }
    }
    best
}

/// Tries to add chain `c` at an end of the main path; returns the nodes
/// added on success.
fn place_chain(m: &mut Main, c: &[u32]) -> Option<Vec<u32>> {
    let k = c.len();
    let (h, t) = (m.head_node(), m.tail_node());
    let (sec, pen) = (m.second(), m.penult());
    // (placement, endpoint matches, join is U-turn-free)
    let opts = [
        (Place::EndFwd, t == c[0], pen != c[1]),
        (Place::BeginFwd, h == c[k - 1], c[k - 2] != sec),
        (Place::BeginRev, h == c[0], c[1] != sec),
        (Place::EndRev, t == c[k - 1], pen != c[k - 2]),
    ];
    let mut chosen = opts.iter().find(|o| o.1 && o.2).map(|o| o.0);
    if chosen.is_none() {
        // partial loop change: reverse a closed part of the main path ending
        // (or starting) at the join so that the join has no U-turn
        for o in opts.iter().filter(|o| o.1) {
            // the chain's node next to the join
            let x = match o.0 {
                Place::EndFwd | Place::BeginRev => c[1],
                Place::BeginFwd | Place::EndRev => c[k - 2],
            };
            if partial_loop_change(m, matches!(o.0, Place::EndFwd | Place::EndRev), x) {
                chosen = Some(o.0);
                break;
            }
        }
    }
    let p = chosen?;
    let added: Vec<u32> = match p {
        Place::EndFwd => c[1..].to_vec(),
        Place::EndRev => c[..k - 1].iter().rev().copied().collect(),
        Place::BeginFwd => c[..k - 1].to_vec(),
        Place::BeginRev => c[1..].iter().rev().copied().collect(),
    };
    match p {
        Place::EndFwd | Place::EndRev => {
            for &v in &added {
                m.push_back(v);
            }
        }
        Place::BeginFwd | Place::BeginRev => {
            for &v in added.iter().rev() {
                m.push_front(v);
            }
        }
    }
    Some(added)
}

/// Reverses a closed part of the main path at its end (`at_end`) or start
/// so that the end's neighbour differs from `x`, without a new U-turn. The
/// shortest such part is taken: the path is walked inwards from that end to
/// the nearest fitting occurrence of the end node, so the search costs no
/// more than the reversal.
fn partial_loop_change(m: &mut Main, at_end: bool, x: u32) -> bool {
    let (e, end, near) = if at_end {
        (m.tail_node(), m.tail, m.penult())
    } else {
        (m.head_node(), m.head, m.second())
    };
    // the fitting occurrences (few: one per visit of e)
    let fits = |m: &Main, j: u32| {
        let before = m.nd(m.prev[j as usize]);
        let after = m.nd(m.next[j as usize]);
        if at_end {
            // new join at j: before -> e -> near; new end: after -> e -> x
            after != x && (before == NIL || before != near)
        } else {
            // new join at j: near -> e -> after; new start: e -> before
            before != x && (after == NIL || after != near)
        }
    };
    let ok: Vec<u32> = m
        .occurrences(e)
        .filter(|&j| j != end && fits(m, j))
        .collect();
    if ok.is_empty() {
        return false;
    }
    let mut j = if at_end {
        m.prev[end as usize]
    } else {
        m.next[end as usize]
    };
    while j != NIL && !ok.contains(&j) {
        j = if at_end {
            m.prev[j as usize]
        } else {
            m.next[j as usize]
        };
    }
    if j == NIL {
        return false;
    }
    if at_end {
        m.reverse(j, end);
    } else {
        m.reverse(end, j);
    }
    true
}

/// Tries to insert loop `l` (l[0] == l[last]) into the main path.
fn insert_loop(m: &mut Main, l: &[u32]) -> bool {
    let k = l.len() - 1; // number of steps
    let closure_u = k >= 2 && l[1] == l[k - 1];
    // (i) the closed main path inserted into the loop at a shared node
    if m.closed() && l.contains(&m.head_node()) {
        let rev: Vec<u32> = l.iter().rev().copied().collect();
        let mn = m.head_node();
        let (sec, pen) = (m.second(), m.penult());
        for lp in [l, &rev[..]] {
            for i in 0..k {
                if lp[i] != mn {
                    continue;
                }
                // l_0..l_{i-1}, [main], l_{i+1}..l_k
                let j1 = i == 0 || lp[i - 1] != sec;
                let j2 = lp[i + 1] != pen;
                if j1 && j2 {
                    // prepend l_0..l_{i-1} in order, append l_{i+1}..l_k
                    let head = m.head;
                    let mut first = NIL;
                    for &v in lp[..i].iter() {
                        let e = m.alloc(v);
                        if first == NIL {
                            first = e;
                        } else {
                            let p = m.node.len() as u32 - 2;
                            m.next[p as usize] = e;
                            m.prev[e as usize] = p;
                        }
                    }
                    if first != NIL {
                        let lastp = m.node.len() as u32 - 1;
                        m.next[lastp as usize] = head;
                        m.prev[head as usize] = lastp;
                        m.head = first;
                    }
                    for &v in &lp[i + 1..] {
                        m.push_back(v);
                    }
                    return true;
                }
            }
        }
    }
    // (ii) the loop inserted into the main path at a shared node, the loop
    // rotated to start there: r = l_i .. l_k(=l_0) .. l_i, so r[1] = l_{i+1}
    // and r[k-1] = l_{i-1} (l_{k-1} for i = 0)
    for i in 0..k {
        if closure_u && i != 0 {
            break;
        }
        let v = l[i];
        let r1 = l[i + 1];
        let rk1 = if i == 0 { l[k - 1] } else { l[i - 1] };
        let mut found: Option<(u32, bool)> = None;
        for ent in m.occurrences(v) {
            let a = m.nd(m.prev[ent as usize]);
            let b = m.nd(m.next[ent as usize]);
            let fwd_ok = (a == NIL || a != r1) && (b == NIL || rk1 != b);
            let rev_ok = (a == NIL || a != rk1) && (b == NIL || r1 != b);
            if fwd_ok || rev_ok {
                found = Some((ent, fwd_ok));
                break;
            }
        }
        if let Some((ent, fwd)) = found {
            let r: Vec<u32> = l[i..].iter().chain(l[1..=i].iter()).copied().collect();
            if fwd {
                m.insert_after(ent, r[1..].iter().copied());
            } else {
                m.insert_after(ent, r[..k].iter().rev().copied());
            }
            return true;
        }
    }
    false
}

/// Algorithms 3 and 4 on a closed walk of one component (internal indices),
/// then the walk is started at `s`; whatever the generator could not join
/// is joined by the transition repair.
pub(crate) fn convert_closed(g: &Graph, seq: Vec<u32>, s: u32) -> Vec<u32> {
    let leaf = |v: u32| g.deg(v) == 1;
    if crate::transitions::avoidable_u_turns(&seq, leaf) == 0 {
        return crate::transitions::finish(seq, s, g.node_count(), leaf);
    }
    let pieces = break_at_u_turns(&seq);
    finish_pieces(g, pieces, s, &seq)
}

/// Generator + finishing, shared with the proposed updater.
pub(crate) fn finish_pieces(
    g: &Graph,
    pieces: Vec<Vec<u32>>,
    s: u32,
    fallback: &[u32],
) -> Vec<u32> {
    let gen = generate(pieces, g.node_count());
    if gen.left.is_empty() {
        return crate::transitions::finish(gen.main, s, g.node_count(), |v| g.deg(v) == 1);
    }
    let mut all: Vec<(&[u32], bool)> = vec![(&gen.main, true)];
    for p in &gen.left {
        all.push((p, true));
    }
    crate::transitions::repaired(&all, s, g.node_count(), fallback)
}

/// Converts any valid walk of `g` (for instance one from `yaman` or
/// `hierholzer`) into one without U-turns at nodes of degree >= 2, each
/// component's closed walk started where it started before. Segments that
/// are not closed walks of a whole component are left as they are.
pub fn convert(g: &Graph, walk: &Walk) -> Walk {
    let segs = walk.segments();
    let mut out = Vec::new();
    for seg in segs {
        let idx: Option<Vec<u32>> = seg.iter().map(|&id| g.index_of(id)).collect();
        match idx {
            Some(ix) if ix.len() >= 3 && ix[0] == ix[ix.len() - 1] => {
                let s = ix[0];
                let c = convert_closed(g, ix, s);
                out.push(c.iter().map(|&v| g.ids[v as usize]).collect::<Vec<_>>());
            }
            _ => out.push(seg),
        }
    }
    Walk::from_segments(out)
}

impl Traversal for Converter {
    fn name(&self) -> &'static str {
        "converter"
    }
    fn plan_report(&self, g: &Graph, start: Option<Point>) -> Result<Planned, Error> {
        let mut rem = vec![2u8; g.edge_count()];
        let mut ptr: Vec<u32> = g.adj_start[..g.node_count()].to_vec();
        let mut before = 0;
        let walk = plan_by_component(g, start, |s| {
            let c = crate::hierholzer::circuit(g, s, &mut rem, &mut ptr, None);
            before += u_turns_in(&c);
            Ok(vec![convert_closed(g, c, s)])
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
    use crate::test_graphs::{converter_example, grid, random_planar};
    use crate::{metrics, validate};

    fn ids(g: &Graph, v: &[u32]) -> Vec<u32> {
        v.iter().map(|&i| g.ids[i as usize]).collect()
    }
    fn idx(g: &Graph, v: &[u32]) -> Vec<u32> {
        v.iter().map(|&i| g.index_of(i).unwrap()).collect()
    }

    /// Section 3.2, step by step as printed.
    #[test]
    fn thesis_example_3_2() {
        let g = converter_example();
        let input = [
            8, 9, 8, 2, 1, 2, 3, 4, 3, 9, 5, 4, 5, 6, 7, 0, 4, 0, 1, 0, 7, 6, 5, 9, 3, 2, 8,
        ];
        validate(&g, &Walk::from_segments([input])).unwrap();
        let pieces = break_at_u_turns(&idx(&g, &input));
        let pieces_ids: Vec<Vec<u32>> = pieces.iter().map(|p| ids(&g, p)).collect();
        assert_eq!(
            pieces_ids,
            vec![
                vec![8, 9],
                vec![9, 8, 2, 1],
                vec![1, 2, 3, 4],
                vec![4, 3, 9, 5, 4],
                vec![4, 5, 6, 7, 0, 4],
                vec![4, 0, 1],
                vec![1, 0, 7, 6, 5, 9, 3, 2, 8],
            ]
        );
        let gen = generate(pieces, g.node_count());
        assert!(gen.left.is_empty());
        let out = ids(&g, &gen.main);
        assert_eq!(
            out,
            vec![1, 0, 4, 5, 6, 7, 0, 4, 3, 9, 8, 2, 1, 0, 7, 6, 5, 9, 3, 2, 8, 9, 5, 4, 3, 2, 1]
        );
        let w = Walk::from_segments([out]);
        validate(&g, &w).unwrap();
        assert_eq!(metrics(&g, &w).u_turns, 0);
    }

    #[test]
    fn chains_left_are_joined_with_each_other() {
        // 4-1-2 and 2-3-4 close up into a loop; 5-6 stays
        let out = join_chains(vec![vec![4, 1, 2], vec![2, 3, 4], vec![5, 6]]);
        assert_eq!(out, vec![vec![4, 1, 2, 3, 4], vec![5, 6]]);
        // no join across a U-turn: 1-2 then 2-1
        let out = join_chains(vec![vec![1, 2], vec![2, 1]]);
        assert_eq!(out.len(), 2);
    }

    #[test]
    fn partial_loop_change_fixes_a_join() {
        // main 1-2-3-1-4 ... constructed directly on a Main
        let mut m = Main::new(&[0, 1, 2, 0, 3], 5, 0);
        // append chain 3-? not needed; test reversal at the start:
        // head 0, occurrence at index 3; the chain wants to join with its node 1
        assert!(partial_loop_change(&mut m, false, 1));
        assert_eq!(m.to_vec(), vec![0, 2, 1, 0, 3]);
        let mut m = Main::new(&[3, 0, 1, 2, 0], 5, 0);
        assert!(partial_loop_change(&mut m, true, 2));
        assert_eq!(m.to_vec(), vec![3, 0, 2, 1, 0]);
    }

    #[test]
    fn converter_removes_hierholzers_u_turns() {
        for g in [grid(6), random_planar(7, 2), converter_example()] {
            let h = crate::hierholzer::Hierholzer.plan(&g, None).unwrap();
            let c = convert(&g, &h);
            validate(&g, &c).unwrap();
            assert_eq!(metrics(&g, &c).u_turns, 0);
            assert_eq!(c.first(), h.first());
        }
    }
}
