//! The last step of an update: the closed walks of the splice and the
//! previous walk's segments kept whole are grouped by island, visited
//! nearest-first and re-started at the node nearest to where the walk is;
//! several pieces of one island and avoidable U-turns go to the transition
//! repair.

use super::{id_at, SpliceStats};
use crate::graph::{Graph, NIL};
use crate::transitions::{finish, repaired, rotation_point};
use crate::{NodeId, Point, Step, Walk};

/// [`Graph::nearest`] (the same node: the nearest to `p` with edges that
/// `ok` accepts, ties to the lowest index), with the distance compared
/// first: `ok` and the degree are only looked at for a node nearer than
/// the best so far.
pub(super) fn nearest(g: &Graph, p: Point, ok: &dyn Fn(u32) -> bool) -> Option<u32> {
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
pub(super) enum Circuit {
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
pub(super) fn assemble(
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
pub(super) fn islands_of(
    g: &Graph,
    steps_prev: &[Step],
    circuits: &[Circuit],
) -> (Vec<u32>, usize) {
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
