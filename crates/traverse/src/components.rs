//! Islands: plan each connected component separately, nearest-first, and
//! join the components' walks with one fast travel each.

use crate::graph::{Graph, Point, NIL};
use crate::{Error, Step, Walk};

/// Calls `f(start_node)` once per component with edges (internal node
/// indices), in nearest-first order: the first component is the one holding
/// the node nearest to `start` (or the first node with an edge), each next
/// one holds the node nearest to where the previous one ended. `f` returns
/// the component's segments (usually one closed walk); segments are joined
/// by travels.
pub(crate) fn plan_by_component(
    g: &Graph,
    start: Option<Point>,
    mut f: impl FnMut(u32) -> Result<Vec<Vec<u32>>, Error>,
) -> Result<Walk, Error> {
    let (comp, ncomp) = g.components();
    let mut done = vec![false; ncomp];
    let mut steps = Vec::with_capacity(4 * g.edge_count() + ncomp);
    let mut here: Option<Point> = start;
    for _ in 0..ncomp {
        let s = match here {
            Some(p) => g.nearest(p, |v| !done[comp[v as usize] as usize]),
            None => (0..g.node_count() as u32)
                .find(|&v| comp[v as usize] != NIL && !done[comp[v as usize] as usize]),
        };
        let Some(s) = s else { break };
        done[comp[s as usize] as usize] = true;
        for seg in f(s)? {
            if seg.len() < 2 {
                continue;
            }
            if !steps.is_empty() {
                steps.push(Step::Travel);
            }
            steps.extend(seg.iter().map(|&v| Step::Node(g.ids[v as usize])));
            here = Some(g.pos[*seg.last().expect("len >= 2") as usize]);
        }
    }
    Ok(Walk { steps })
}

/// U-turns no double tracing of `g` can avoid for this walk's starts: one
/// per degree-1 node, less those where a segment starts (a closed walk
/// starting at a leaf turns there at its ends, which is not a motion).
pub(crate) fn forced_u_turns(g: &Graph, walk: &Walk) -> usize {
    let leaves = (0..g.node_count() as u32)
        .filter(|&v| g.deg(v) == 1)
        .count();
    if leaves == 0 {
        return 0;
    }
    let mut starts = 0;
    let mut first: Option<crate::NodeId> = None;
    let mut last: Option<crate::NodeId> = None;
    let mut len = 0usize;
    let mut close = |first: Option<crate::NodeId>, last: Option<crate::NodeId>, len: usize| {
        if let (Some(f), Some(l)) = (first, last) {
            if len > 1 && f == l && g.degree(f) == Some(1) {
                starts += 1;
            }
        }
    };
    for s in &walk.steps {
        match *s {
            Step::Node(id) => {
                if first.is_none() {
                    first = Some(id);
                }
                last = Some(id);
                len += 1;
            }
            Step::Travel => {
                close(first, last, len);
                first = None;
                last = None;
                len = 0;
            }
        }
    }
    close(first, last, len);
    leaves.saturating_sub(starts)
}
