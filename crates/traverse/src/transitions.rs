//! The transition view of a double tracing, and the guaranteed U-turn
//! repair every U-turn-free algorithm falls back to.
//!
//! A closed walk through the doubled graph is, at each node v, a pairing of
//! the 2 deg(v) edge ends ("darts") at v: the walk arrives through one dart
//! of a pair and leaves through the other. A U-turn is a pair whose two
//! darts are the two copies of the same edge. Two facts make a U-turn-free
//! closed walk exist in every connected graph of minimum degree 2:
//!
//! 1. A U-turn pair (x, y) at a node v of degree >= 2 can be re-paired with
//!    any other pair (p, q) at v into (x, p), (y, q): p and q are not copies
//!    of x's edge (each edge has exactly two darts at v), so neither new pair
//!    is a U-turn. This may split the walk into several closed trails.
//! 2. Two different closed trails through the same node v, with pairs (x, y)
//!    and (p, q) there, become one closed trail when re-paired as (x, p),
//!    (y, q) or as (x, q), (y, p); if neither old pair is a U-turn, at least
//!    one of the two re-pairings has none either (each failure needs a
//!    neighbour to repeat, and the four ways to fail both re-pairings each
//!    contradict an old pair being U-turn-free).
//!
//! So: fix every U-turn at nodes of degree >= 2 with (1), then merge trails
//! with (2) along a union-find until one trail is left: O(E alpha(E)). Only
//! degree-1 nodes keep their (forced) U-turn, and even that one disappears
//! when the walk starts there. This is the thesis's converter idea (break at
//! U-turns, rejoin with reversals and loop changes; a re-pairing is exactly
//! a loop change or a partial reversal) made total: it never gets stuck.

use crate::graph::NIL;
#[cfg(test)]
use crate::walk::u_turns_in;

/// Darts of a set of trails: dart `2i` and `2i + 1` are the two ends of
/// the i-th traversal; `trans` pairs darts at the same node.
pub(crate) struct Ts {
    node: Vec<u32>,
    nbr: Vec<u32>,
    trans: Vec<u32>,
}

impl Ts {
    /// Builds the darts of `pieces` (node sequences). Closed pieces (first ==
    /// last and `closed`) pair their end with their start; the open ends of
    /// the other pieces are paired at their nodes, avoiding U-turns where
    /// the open ends allow.
    pub fn from_pieces<'a>(pieces: impl IntoIterator<Item = (&'a [u32], bool)>) -> Ts {
        let mut node = Vec::new();
        let mut nbr = Vec::new();
        let mut trans = Vec::new();
        let mut open: Vec<u32> = Vec::new();
        for (seq, closed) in pieces {
            if seq.len() < 2 {
                continue;
            }
            let base = node.len() as u32;
            for w in seq.windows(2) {
                node.push(w[0]);
                nbr.push(w[1]);
                node.push(w[1]);
                nbr.push(w[0]);
                trans.push(NIL);
                trans.push(NIL);
            }
            let steps = (seq.len() - 1) as u32;
            for i in 1..steps {
                let a = base + 2 * (i - 1) + 1;
                let b = base + 2 * i;
                trans[a as usize] = b;
                trans[b as usize] = a;
            }
            let first = base;
            let last = base + 2 * (steps - 1) + 1;
            if closed && seq[0] == seq[seq.len() - 1] {
                trans[first as usize] = last;
                trans[last as usize] = first;
            } else {
                open.push(first);
                open.push(last);
            }
        }
        let mut ts = Ts { node, nbr, trans };
        // pair open ends per node: sorted by (node, neighbour), pair the j-th
        // with the (j + h)-th of the node's h * 2 open ends, so the two ends
        // of one edge (adjacent in the order) are only paired when forced
        open.sort_unstable_by_key(|&d| (ts.node[d as usize], ts.nbr[d as usize]));
        let mut i = 0;
        while i < open.len() {
            let v = ts.node[open[i] as usize];
            let mut j = i;
            while j < open.len() && ts.node[open[j] as usize] == v {
                j += 1;
            }
            let group = &open[i..j];
            let h = group.len() / 2;
            for k in 0..h {
                let (a, b) = (group[k], group[k + h]);
                ts.trans[a as usize] = b;
                ts.trans[b as usize] = a;
            }
            // an odd count cannot happen for a covering of all copies; a
            // leftover end stays unpaired and ends its trail
            i = j;
        }
        ts
    }

    fn is_u(&self, a: u32, b: u32) -> bool {
        self.nbr[a as usize] == self.nbr[b as usize]
    }

    /// Steps (1) and (2) of the module docs. `nodes` bounds the node indices.
    pub fn repair(&mut self, nodes: usize) {
        let nd = self.node.len();
        // darts grouped by node (counting sort)
        let mut start = vec![0u32; nodes + 1];
        for &v in &self.node {
            start[v as usize + 1] += 1;
        }
        for v in 0..nodes {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut by_node = vec![0u32; nd];
        for (d, &v) in self.node.iter().enumerate() {
            by_node[fill[v as usize] as usize] = d as u32;
            fill[v as usize] += 1;
        }
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        let collect = |ts: &Ts, v: usize, pairs: &mut Vec<(u32, u32)>| {
            pairs.clear();
            for &d in &by_node[start[v] as usize..start[v + 1] as usize] {
                let t = ts.trans[d as usize];
                if t != NIL && d < t {
                    pairs.push((d, t));
                }
            }
        };
        // (1) remove U-turns
        for v in 0..nodes {
            if start[v + 1] - start[v] < 4 {
                continue;
            }
            collect(self, v, &mut pairs);
            let k = pairs.len();
            for i in 0..k {
                let (x, y) = pairs[i];
                if !self.is_u(x, y) || k < 2 {
                    continue;
                }
                let j = (i + 1) % k;
                let (p, q) = pairs[j];
                self.set(x, p);
                self.set(y, q);
                pairs[i] = (x, p);
                pairs[j] = (y, q);
            }
        }
        // trail labels
        let mut label = vec![NIL; nd];
        let mut ntrails = 0u32;
        for d0 in 0..nd as u32 {
            if label[d0 as usize] != NIL {
                continue;
            }
            // walk backwards to an open end if the trail is open, so the whole
            // trail gets one label
            let mut s = d0;
            let mut guard = 0;
            loop {
                let o = self.trans[s as usize];
                if o == NIL || guard > nd {
                    break;
                }
                let back = o ^ 1;
                if back == d0 {
                    break;
                }
                s = back;
                guard += 1;
            }
            let mut cur = s;
            loop {
                label[cur as usize] = ntrails;
                let o = cur ^ 1;
                label[o as usize] = ntrails;
                let t = self.trans[o as usize];
                if t == NIL || t == s || label[t as usize] != NIL {
                    break;
                }
                cur = t;
            }
            ntrails += 1;
        }
        if ntrails <= 1 {
            return;
        }
        // (2) merge trails
        let mut uf: Vec<u32> = (0..ntrails).collect();
        fn find(uf: &mut [u32], mut a: u32) -> u32 {
            while uf[a as usize] != a {
                uf[a as usize] = uf[uf[a as usize] as usize];
                a = uf[a as usize];
            }
            a
        }
        for v in 0..nodes {
            collect(self, v, &mut pairs);
            if pairs.len() < 2 {
                continue;
            }
            for j in 1..pairs.len() {
                let (x, y) = pairs[0];
                let (p, q) = pairs[j];
                let r1 = find(&mut uf, label[x as usize]);
                let r2 = find(&mut uf, label[p as usize]);
                if r1 == r2 {
                    continue;
                }
                let a_ok = !self.is_u(x, p) && !self.is_u(y, q);
                let b_ok = !self.is_u(x, q) && !self.is_u(y, p);
                if a_ok || !b_ok {
                    self.set(x, p);
                    self.set(y, q);
                    pairs[0] = (x, p);
                    pairs[j] = (y, q);
                } else {
                    self.set(x, q);
                    self.set(y, p);
                    pairs[0] = (x, q);
                    pairs[j] = (y, p);
                }
                uf[r2 as usize] = r1;
            }
        }
    }

    fn set(&mut self, a: u32, b: u32) {
        self.trans[a as usize] = b;
        self.trans[b as usize] = a;
    }

    /// The closed walk from node `s`, cut open at a pair at `s` (a U-turn
    /// pair if there is one, so a forced U-turn at a leaf start vanishes;
    /// otherwise `prefer` if it is a dart at `s`, else the first). Returns
    /// None when `s` has no dart.
    pub fn walk_from(&self, s: u32, prefer: Option<u32>) -> Option<Vec<u32>> {
        let mut cut: Option<(u32, u32)> = None;
        for d in 0..self.node.len() as u32 {
            if self.node[d as usize] != s {
                continue;
            }
            let t = self.trans[d as usize];
            if t == NIL {
                cut = Some((NIL, d));
                break;
            }
            if self.is_u(d, t) {
                cut = Some((t, d));
                break;
            }
            if cut.is_none() || Some(d) == prefer {
                cut = Some((t, d));
            }
        }
        let (arrive, leave) = cut?;
        let mut out = vec![s];
        let mut cur = leave;
        for _ in 0..self.node.len() {
            let o = cur ^ 1;
            out.push(self.node[o as usize]);
            if o == arrive {
                break;
            }
            let t = self.trans[o as usize];
            if t == NIL {
                break;
            }
            cur = t;
        }
        Some(out)
    }
}

/// Turns a closed walk of one component (internal node indices, first ==
/// last) into a closed walk starting and ending at `s` with as few U-turns
/// as possible: none at nodes of degree >= 2. A walk that is already
/// U-turn-free is only rotated (when its end-to-start join is not a U-turn
/// or it already starts at `s`).
pub(crate) fn finish(seq: Vec<u32>, s: u32, nodes: usize, leaf: impl Fn(u32) -> bool) -> Vec<u32> {
    if seq.len() < 3 || seq[0] != seq[seq.len() - 1] {
        return repaired(&[(&seq, false)], s, nodes, &seq);
    }
    // U-turns only at degree-1 nodes are forced: nothing to repair
    if avoidable_u_turns(&seq, &leaf) == 0 {
        match rotate_closed(seq, s, &leaf) {
            Ok(out) => return out,
            Err(seq) => return repaired(&[(&seq, true)], s, nodes, &seq),
        }
    }
    repaired(&[(&seq, true)], s, nodes, &seq)
}

/// Re-starts a closed U-turn-free walk (first == last, any node labels) at
/// `s` without creating a U-turn; gives the walk back when that is not
/// possible (`s` absent, or an end-to-start U-turn that cannot be moved).
pub(crate) fn rotate_closed(
    mut seq: Vec<u32>,
    s: u32,
    leaf: impl Fn(u32) -> bool,
) -> Result<Vec<u32>, Vec<u32>> {
    match rotation_point(&mut seq, s, leaf) {
        Some(0) => Ok(seq),
        Some(i) => {
            let mut out = Vec::with_capacity(seq.len());
            out.extend_from_slice(&seq[i..]);
            out.extend_from_slice(&seq[1..=i]);
            Ok(out)
        }
        None => Err(seq),
    }
}

/// Where to re-start the closed U-turn-free walk `seq` at `s`: an index
/// `i` with `seq[i] == s` such that `seq[i..]` then `seq[1..=i]` has no
/// new U-turn (the walk may first be changed in place so that its
/// end-to-start join is no U-turn); None when `s` is absent or the join
/// cannot be fixed.
pub(crate) fn rotation_point<T: Copy + PartialEq>(
    seq: &mut [T],
    s: T,
    leaf: impl Fn(T) -> bool,
) -> Option<usize> {
    let n = seq.len();
    if n < 3 || seq[0] != seq[n - 1] {
        return None;
    }
    if seq[0] == s {
        return Some(0);
    }
    if seq[1] == seq[n - 2] && !leaf(seq[0]) {
        // The end-to-start join v <- x, v -> x is a U-turn. With v also
        // inside, v x P a v b Q x v, reversing the part after that inner
        // v gives v x P a v x Q' b v: the join is now b, x and the inner
        // v joins a, x; neither a nor b is x (x's two copies are the
        // join's), so no U-turn anywhere, and the walk can be rotated.
        if let Some(i) = (1..n - 1).find(|&i| seq[i] == seq[0]) {
            seq[i..].reverse();
        }
    }
    if seq[1] == seq[n - 2] && !leaf(seq[0]) {
        return None;
    }
    seq.iter().position(|&v| v == s)
}

/// U-turns of a node sequence at nodes that are not leaves.
pub(crate) fn avoidable_u_turns(seq: &[u32], leaf: impl Fn(u32) -> bool) -> usize {
    seq.windows(3)
        .filter(|w| w[0] == w[2] && !leaf(w[1]))
        .count()
}

/// Repairs a set of pieces covering one component and walks it from `s`.
pub(crate) fn repaired(
    pieces: &[(&[u32], bool)],
    s: u32,
    nodes: usize,
    fallback: &[u32],
) -> Vec<u32> {
    let mut ts = Ts::from_pieces(pieces.iter().copied());
    ts.repair(nodes);
    ts.walk_from(s, Some(0))
        .unwrap_or_else(|| fallback.to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repair_removes_u_turns_of_a_square_walk() {
        // square 0-1-2-3, walk with U-turns at every corner:
        // 0-1-0-3-2-3-0? build the doubled square as 0-1-0-3-2-1-2-3-0
        let seq = vec![0, 1, 0, 3, 2, 1, 2, 3, 0];
        assert!(u_turns_in(&seq) > 0);
        let out = finish(seq, 0, 4, |_| false);
        assert_eq!(u_turns_in(&out), 0, "{out:?}");
        assert_eq!(out.len(), 9);
        assert_eq!(out[0], 0);
        assert_eq!(out[8], 0);
        // every edge still twice
        let mut c = std::collections::HashMap::new();
        for w in out.windows(2) {
            *c.entry((w[0].min(w[1]), w[0].max(w[1]))).or_insert(0) += 1;
        }
        assert!(c.values().all(|&n| n == 2), "{c:?}");
        assert_eq!(c.len(), 4);
    }

    #[test]
    fn a_u_turn_join_is_fixed_before_rotating() {
        // square 0-1-2-3 plus triangle 0-4-5 sharing node 0: the walk
        // 0-1-2-3-0-4-5-0-3-2-1-0 is U-turn-free inside, its join 1-0-1 is
        // not; starting it at 2 needs the join fixed first
        let seq = vec![0, 1, 2, 3, 0, 4, 5, 0, 3, 2, 1, 0];
        assert_eq!(u_turns_in(&seq), 0);
        let out = finish(seq, 2, 6, |_| false);
        assert_eq!(out[0], 2);
        assert_eq!(u_turns_in(&out), 0, "{out:?}");
        assert_eq!(out.len(), 12);
    }

    #[test]
    fn a_leaf_start_hides_its_u_turn() {
        // path 0-1-2 doubled: the only tracing is 0-1-2-1-0
        let out = finish(vec![1, 2, 1, 0, 1], 0, 3, |v| v != 1);
        assert_eq!(out, vec![0, 1, 2, 1, 0]);
        assert_eq!(u_turns_in(&out), 1); // at 2, forced
    }
}
