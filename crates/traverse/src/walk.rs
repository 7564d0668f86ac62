//! A layer's path ([`Walk`]), its checker ([`validate`]) and its numbers
//! ([`metrics`]).

use crate::graph::{Graph, NodeId, NIL};
use crate::Error;

/// One step of a walk: arrive at a node (extruding along the edge from the
/// previous node), or a fast travel to the next node (no extrusion).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Step {
    Node(NodeId),
    Travel,
}

/// A layer's path: closed walks (one per connected component for the
/// algorithms that need no travel inside a component) joined by
/// [`Step::Travel`]. The move from wherever the tool is to the first node is
/// not part of the walk.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Walk {
    pub steps: Vec<Step>,
}

impl Walk {
    /// The node sequences between travels.
    pub fn segments(&self) -> Vec<Vec<NodeId>> {
        let mut out = vec![Vec::new()];
        for s in &self.steps {
            match *s {
                Step::Node(id) => out.last_mut().expect("nonempty").push(id),
                Step::Travel => out.push(Vec::new()),
            }
        }
        out.retain(|s| !s.is_empty());
        out
    }
    /// The first node, if any.
    pub fn first(&self) -> Option<NodeId> {
        self.steps.iter().find_map(|s| match s {
            Step::Node(id) => Some(*id),
            Step::Travel => None,
        })
    }
    /// The last node, if any.
    pub fn last(&self) -> Option<NodeId> {
        self.steps.iter().rev().find_map(|s| match s {
            Step::Node(id) => Some(*id),
            Step::Travel => None,
        })
    }
    /// Builds a walk from node sequences, one per segment, joined by travels.
    pub fn from_segments<I, S>(segments: I) -> Walk
    where
        I: IntoIterator<Item = S>,
        S: IntoIterator<Item = NodeId>,
    {
        let mut steps = Vec::new();
        for seg in segments {
            let before = steps.len();
            if before > 0 {
                steps.push(Step::Travel);
            }
            steps.extend(seg.into_iter().map(Step::Node));
            if steps.len() == before + usize::from(before > 0) {
                steps.truncate(before);
            }
        }
        Walk { steps }
    }
}

impl std::fmt::Display for Walk {
    /// Node ids separated by `-`, travels shown as ` -> ` (the thesis's
    /// notation, `1-2-0-2-1->-3-2-3`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut prev_node = false;
        for s in &self.steps {
            match s {
                Step::Node(id) => {
                    if prev_node {
                        f.write_str("-")?;
                    }
                    write!(f, "{id}")?;
                    prev_node = true;
                }
                Step::Travel => {
                    f.write_str("->-")?;
                    prev_node = false;
                }
            }
        }
        Ok(())
    }
}

/// Checks that `walk` is a double tracing of `g`: every step between two
/// nodes follows an edge, every edge is traversed exactly twice (once per
/// copy of the doubled edge, in either direction), travels only join
/// segments (none first, last or doubled) and no segment is a lone node.
/// The first failure is reported with its step index.
pub fn validate(g: &Graph, walk: &Walk) -> Result<(), Error> {
    let mut count = vec![0u32; g.edge_count()];
    let mut prev: u32 = NIL;
    let mut seg_len = 0usize;
    for (i, s) in walk.steps.iter().enumerate() {
        match *s {
            Step::Travel => {
                if i == 0 || i + 1 == walk.steps.len() || prev == NIL {
                    return Err(Error::BadTravel { step: i });
                }
                if seg_len < 2 {
                    return Err(Error::LoneNode { step: i - 1 });
                }
                prev = NIL;
                seg_len = 0;
            }
            Step::Node(id) => {
                let v = g.index_of(id).ok_or(Error::UnknownStep { step: i, id })?;
                if prev != NIL {
                    let e = g.edge_between(prev, v).ok_or(Error::NotAnEdge {
                        step: i,
                        a: g.ids[prev as usize],
                        b: id,
                    })?;
                    count[e as usize] += 1;
                    if count[e as usize] > 2 {
                        return Err(Error::EdgeCount {
                            a: g.ids[prev as usize],
                            b: id,
                            count: count[e as usize] as usize,
                            step: Some(i),
                        });
                    }
                }
                prev = v;
                seg_len += 1;
            }
        }
    }
    if seg_len == 1 {
        return Err(Error::LoneNode {
            step: walk.steps.len() - 1,
        });
    }
    for (e, &c) in count.iter().enumerate() {
        if c != 2 {
            let [a, b] = g.edges[e];
            return Err(Error::EdgeCount {
                a: g.ids[a as usize],
                b: g.ids[b as usize],
                count: c as usize,
                step: None,
            });
        }
    }
    Ok(())
}

/// The thesis's table columns for one layer's walk.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Metrics {
    /// Edges of the graph traversed twice (each edge is doubled to make the
    /// graph Eulerian); equals `g.edge_count()` for a valid walk.
    pub edges_doubled: usize,
    /// Number of [`Step::Travel`]s.
    pub fast_travels: usize,
    /// Number of places where the walk goes u->v and immediately v->u. The
    /// join of a closed walk's end to its own start is not a motion and is
    /// not counted.
    pub u_turns: usize,
    /// Total length of the extruding moves.
    pub length: f64,
    /// Total length of the fast travels (straight lines between the nodes
    /// they join).
    pub travel_length: f64,
}

/// Computes [`Metrics`] for any walk; steps naming unknown nodes are skipped.
pub fn metrics(g: &Graph, walk: &Walk) -> Metrics {
    let mut m = Metrics::default();
    let mut count = vec![0u8; g.edge_count()];
    // (node before previous, previous), both internal or NIL
    let mut pp: u32 = NIL;
    let mut p: u32 = NIL;
    let mut last_node: u32 = NIL;
    let mut travelling = false;
    for s in &walk.steps {
        match *s {
            Step::Travel => {
                m.fast_travels += 1;
                travelling = true;
                pp = NIL;
                p = NIL;
            }
            Step::Node(id) => {
                let Some(v) = g.index_of(id) else {
                    pp = NIL;
                    p = NIL;
                    continue;
                };
                if travelling && last_node != NIL {
                    m.travel_length += g.len(last_node, v);
                }
                travelling = false;
                if p != NIL {
                    if let Some(e) = g.edge_between(p, v) {
                        m.length += g.len(p, v);
                        count[e as usize] = count[e as usize].saturating_add(1);
                    }
                    if pp == v {
                        m.u_turns += 1;
                    }
                }
                pp = p;
                p = v;
                last_node = v;
            }
        }
    }
    m.edges_doubled = count.iter().filter(|&&c| c >= 2).count();
    m
}

/// U-turn count of an internal node sequence (interior positions only).
pub(crate) fn u_turns_in(seq: &[u32]) -> usize {
    seq.windows(3).filter(|w| w[0] == w[2]).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::Point;

    fn triangle() -> Graph {
        Graph::new(
            [
                (0, Point::new(0.0, 0.0)),
                (1, Point::new(3.0, 0.0)),
                (2, Point::new(0.0, 4.0)),
            ],
            [(0, 1), (1, 2), (2, 0)],
        )
        .unwrap()
    }

    #[test]
    fn validate_accepts_double_tracings_only() {
        let g = triangle();
        let ok = Walk::from_segments([vec![0, 1, 2, 0, 1, 2, 0]]);
        validate(&g, &ok).unwrap();
        let m = metrics(&g, &ok);
        assert_eq!(m.u_turns, 0);
        assert_eq!(m.fast_travels, 0);
        assert_eq!(m.edges_doubled, 3);
        assert!((m.length - 24.0).abs() < 1e-12); // 2 * (3 + 4 + 5)
                                                  // with u-turns, still valid
        let u = Walk::from_segments([vec![0, 1, 0, 2, 1, 2, 0]]);
        validate(&g, &u).unwrap();
        assert_eq!(metrics(&g, &u).u_turns, 2); // 0-1-0 and 2-1-2
                                                // a missing traversal
        let short = Walk::from_segments([vec![0, 1, 2, 0, 1, 2]]);
        assert_eq!(
            validate(&g, &short).unwrap_err(),
            Error::EdgeCount {
                a: 2,
                b: 0,
                count: 1,
                step: None
            }
        );
        // not an edge
        let g2 = Graph::new(
            [
                (0, Point::default()),
                (1, Point::default()),
                (2, Point::default()),
            ],
            [(0, 1), (1, 2)],
        )
        .unwrap();
        assert_eq!(
            validate(&g2, &Walk::from_segments([vec![0, 2]])).unwrap_err(),
            Error::NotAnEdge {
                step: 1,
                a: 0,
                b: 2
            }
        );
        // travel placement
        let t = Walk {
            steps: vec![Step::Travel, Step::Node(0)],
        };
        assert_eq!(validate(&g, &t).unwrap_err(), Error::BadTravel { step: 0 });
    }

    #[test]
    fn metrics_counts_travels_and_their_length() {
        let g = triangle();
        let w = Walk::from_segments([vec![0, 1, 0], vec![2, 1, 2, 0, 2]]);
        let m = metrics(&g, &w);
        assert_eq!(m.fast_travels, 1);
        assert!((m.travel_length - 4.0).abs() < 1e-12); // 0 -> 2
        assert_eq!(m.u_turns, 3); // 0-1-0, 2-1-2, 2-0-2
        validate(&g, &w).unwrap();
        assert_eq!(w.to_string(), "0-1-0->-2-1-2-0-2");
    }
}
