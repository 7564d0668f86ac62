//! Step 3 of an update, the splice: the ends of the runs, of the new edges
//! and of the chains of free nodes are paired at every splice node without
//! a U-turn, and the loops that gives are merged into closed walks while
//! they are written out.

use super::Circuit;
use super::{Bufs, Chain, Splice, CHAIN, FREE, VISITED};
use crate::graph::NIL;
use crate::{NodeId, Step};

impl Splice<'_> {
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
    pub(super) fn pair_ends(&mut self, circuits: &mut Vec<Circuit>, merges: &mut usize) -> bool {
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
