//! Step 1 of an update, the diff: the two layers' sorted edge keys merged
//! in one branchless pass, and the ends of the edges only one of them has
//! flagged as splice nodes.

use super::Splice;
use crate::graph::{EdgeKeys, Graph, KEY_END, NIL};
use crate::NodeId;

/// One step of a branchless merge: both keys are written, the one missing
/// on the other side is kept. `ng <= i` and `nn <= j` before the step
/// stay so after it (`ng` grows only when `i` does, `nn` only with `j`).
///
/// # Safety
///
/// `*i < p.len()`, `*j < n.len()`, `*ng < g.len()` and `*nn < w.len()`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn merge_step(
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
    // SAFETY: the four positions are in their slices (the caller's
    // contract above)
    let (x, y) = unsafe {
        let (x, y) = (*p.get_unchecked(*i), *n.get_unchecked(*j));
        *g.get_unchecked_mut(*ng) = x;
        *w.get_unchecked_mut(*nn) = y;
        (x, y)
    };
    *ng += usize::from(x < y);
    *nn += usize::from(y < x);
    *i += usize::from(x <= y);
    *j += usize::from(y <= x);
}

/// The keys only `pk` has to `gone[..ng]` and those only `nk` has to
/// `new[..nn]`; returns `(ng, nn)`. `gone` and `new` need room for
/// `pk.len() + 1` and `nk.len() + 1` keys, with [`KEY_END`] counted
/// (checked; every slot is written before it is read: no clearing).
///
/// Each step of a merge waits for the loads the previous one chose, so two
/// halves (split at `pk`'s middle key `m`) are merged side by side, each
/// stopped by keys of its own instead of bounds checks (the argument is at
/// the loops).
pub(super) fn merge_diff(
    pk: &EdgeKeys,
    nk: &EdgeKeys,
    gone: &mut [u64],
    new: &mut [u64],
) -> (usize, usize) {
    // Both are strictly increasing and end with KEY_END = u64::MAX, which
    // no key before it equals (the invariant of every EdgeKeys: its
    // constructor checks it and its field is private); so neither is empty
    // and every key but the last is below KEY_END.
    let (pk, nk) = (pk.as_slice(), nk.as_slice());
    debug_assert!(pk.last() == Some(&KEY_END) && nk.last() == Some(&KEY_END));
    assert!(gone.len() > pk.len() && new.len() > nk.len());
    // the first half: pk[..h] and nk[..hb], stopped by pk[h] = m and
    // nk[hb], the first key of nk that is at least m (hb < nk.len(): the
    // last key, KEY_END, is at least m)
    let h = (pk.len() - 1) / 2;
    let m = pk[h];
    let hb = nk.partition_point(|&k| k < m);
    assert!(hb < nk.len());
    let (ga, gb) = gone.split_at_mut(h + 1);
    let (wa, wb) = new.split_at_mut(hb + 1);
    let (pb, nb) = (&pk[h..], &nk[hb..]);
    let (mut i1, mut j1, mut a1, mut b1) = (0, 0, 0, 0);
    let (mut i2, mut j2, mut a2, mut b2) = (0, 0, 0, 0);
    let (ep, en) = (pb.len() - 1, nb.len() - 1);
    // Why every merge_step below is in bounds. Both halves keep
    // `a <= i` and `b <= j` (merge_step's note; all start at 0).
    // First half (pk, nk; ga.len() = h + 1, wa.len() = hb + 1): i1 <= h and
    // j1 <= hb hold throughout, and a step is taken only while
    // (i1, j1) != (h, hb). At i1 < h, j1 < hb each grows by at most one. At
    // i1 = h, j1 < hb: x = m > nk[j1] (nk is increasing and nk[j1] < m by
    // the choice of hb), so i1 stays and j1 grows to at most hb. At
    // j1 = hb, i1 < h: y = nk[hb] >= m > pk[i1] (pk is strictly
    // increasing), so j1 stays and i1 grows to at most h. So i1 <= h <
    // pk.len(), j1 <= hb < nk.len(), a1 <= i1 < ga.len(), b1 <= j1 <
    // wa.len().
    // Second half (pb, nb, both ending with KEY_END and below it before;
    // gb.len() = gone.len() - h - 1 >= pk.len() - h = pb.len(), likewise
    // wb.len() >= nb.len()): i2 <= ep and j2 <= en throughout, a step only
    // while (i2, j2) != (ep, en), by the same argument with KEY_END as
    // both stoppers (at i2 = ep, j2 < en: x = KEY_END > y). So i2 <
    // pb.len(), j2 < nb.len(), a2 <= i2 < gb.len(), b2 <= j2 < wb.len().
    while (i1 != h || j1 != hb) && (i2 != ep || j2 != en) {
        // SAFETY: see above (both halves, each while it has steps left)
        unsafe {
            merge_step(pk, nk, ga, wa, &mut i1, &mut j1, &mut a1, &mut b1);
            merge_step(pb, nb, gb, wb, &mut i2, &mut j2, &mut a2, &mut b2);
        }
    }
    while i1 != h || j1 != hb {
        // SAFETY: see above (first half)
        unsafe { merge_step(pk, nk, ga, wa, &mut i1, &mut j1, &mut a1, &mut b1) };
    }
    while i2 != ep || j2 != en {
        // SAFETY: see above (second half)
        unsafe { merge_step(pb, nb, gb, wb, &mut i2, &mut j2, &mut a2, &mut b2) };
    }
    // (the stoppers were written at a1 and b1 and not kept)
    gone.copy_within(h + 1..h + 1 + a2, a1);
    new.copy_within(hb + 1..hb + 1 + b2, b1);
    (a1 + a2, b1 + b2)
}

impl Splice<'_> {
    /// Step 1: flags the ends of edges only one layer has; returns the new
    /// edges (node pairs of `g`) and the number of vanished ones.
    pub(super) fn diff(&mut self, prev: &Graph, added: &mut Vec<[u32; 2]>) -> usize {
        let (pk, nk) = (&prev.keys, &self.g.keys);
        added.clear();
        // the merge, without branches on the keys: each step writes both
        // keys and keeps the one that is missing on the other side
        let mut gone = std::mem::take(&mut self.b.gone);
        let mut new = std::mem::take(&mut self.b.new);
        // (every slot is written before it is read: no clearing)
        if gone.len() <= pk.as_slice().len() {
            gone.resize(pk.as_slice().len() + 1, 0);
        }
        if new.len() <= nk.as_slice().len() {
            new.resize(nk.as_slice().len() + 1, 0);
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
}
