//! Step 2 of an update, the cut: one pass over the previous walk that
//! keeps its runs (pieces that traverse only edges both layers have and
//! turn only at unchanged nodes). The checked cut accepts any walk; the
//! trusted cut, for the walk the updater itself issued for the previous
//! graph, only compares the steps with the issued ones.

use super::{id_at, Run, Splice, ABSENT};
use crate::graph::NIL;
use crate::{NodeId, Step};

impl Splice<'_> {
    /// Step 2: one pass over the previous walk. Returns false when it cut
    /// at a node that was not a splice node yet (which is now one): the
    /// pass must then be run again.
    pub(super) fn cut(&mut self, used: &mut [u8]) -> bool {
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
    pub(super) fn cut_trusted(&mut self) -> bool {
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
}
