//! The plain graph every traversal works on: nodes with caller-given stable
//! identities and 2D positions, undirected simple edges.

use crate::Error;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

/// A node's identity, chosen by the caller. The planner uses topological ids
/// that persist from layer to layer; a robot planner may use anything.
pub type NodeId = u32;

/// A position in the plane (mm for printers, m for robots; only ratios matter).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

impl Point {
    pub fn new(x: f64, y: f64) -> Self {
        Point { x, y }
    }
    /// Euclidean distance.
    pub fn dist(self, o: Point) -> f64 {
        ((self.x - o.x).powi(2) + (self.y - o.y).powi(2)).sqrt()
    }
    fn dist2(self, o: Point) -> f64 {
        (self.x - o.x).powi(2) + (self.y - o.y).powi(2)
    }
}

/// Sentinel for "no node / no entry" in internal index arrays.
pub(crate) const NIL: u32 = u32::MAX;

/// How caller ids map to internal indices: a direct table when the ids are
/// dense enough, a hash map otherwise (ids up to `u32::MAX` are allowed).
#[derive(Clone, Debug)]
enum IdIndex {
    Dense(Vec<u32>),
    Sparse(IdTable),
}

/// Open-addressing hash table from id to index (multiplicative hashing,
/// linear probing, at most half full): far cheaper than a `HashMap` with
/// SipHash for the lookups every walk step needs.
#[derive(Clone, Debug)]
struct IdTable {
    shift: u32,
    slots: Vec<(NodeId, u32)>,
}

impl IdTable {
    fn with_capacity(n: usize) -> IdTable {
        let cap = (2 * n).next_power_of_two().max(16);
        IdTable {
            shift: 64 - cap.trailing_zeros(),
            slots: vec![(0, NIL); cap],
        }
    }
    #[inline]
    fn slot(&self, id: NodeId) -> usize {
        ((id as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> self.shift) as usize
    }
    /// Inserts; returns false if the id is already there.
    fn insert(&mut self, id: NodeId, v: u32) -> bool {
        let mask = self.slots.len() - 1;
        let mut i = self.slot(id);
        loop {
            let (k, x) = self.slots[i];
            if x == NIL {
                self.slots[i] = (id, v);
                return true;
            }
            if k == id {
                return false;
            }
            i = (i + 1) & mask;
        }
    }
    #[inline]
    fn get(&self, id: NodeId) -> Option<u32> {
        let mask = self.slots.len() - 1;
        let mut i = self.slot(id);
        loop {
            let (k, x) = self.slots[i];
            if x == NIL {
                return None;
            }
            if k == id {
                return Some(x);
            }
            i = (i + 1) & mask;
        }
    }
}

/// An undirected simple graph with positioned nodes.
///
/// Internally nodes are numbered `0..node_count()` in the order given, and
/// each node's neighbours are kept sorted counter-clockwise by direction
/// (starting from the +x axis, ties by neighbour index), which is the
/// rotation system used to find the cells (faces) of the drawing.
#[derive(Debug)]
pub struct Graph {
    pub(crate) ids: Vec<NodeId>,
    pub(crate) pos: Vec<Point>,
    pub(crate) edges: Vec<[u32; 2]>,
    /// CSR adjacency: node v's entries are `adj[adj_start[v]..adj_start[v+1]]`.
    pub(crate) adj_start: Vec<u32>,
    /// (neighbour, edge index) per entry.
    pub(crate) adj: Vec<(u32, u32)>,
    /// For each adjacency entry (a dart u->w), the entry of the reverse dart w->u.
    pub(crate) twin: Vec<u32>,
    index: IdIndex,
    /// [`edge_key`] of every edge, sorted, then [`KEY_END`].
    pub(crate) keys: EdgeKeys,
    pub(crate) faces: OnceLock<crate::faces::Faces>,
    comps: OnceLock<(Vec<u32>, usize)>,
    /// This graph's own number (every graph and every clone gets another):
    /// the updater records the walk it returned with the number of its
    /// graph, so that it knows the walk again when it comes back as the
    /// previous layer's (see `splice::State::issue`).
    pub(crate) serial: u64,
}

impl Clone for Graph {
    fn clone(&self) -> Self {
        Graph {
            ids: self.ids.clone(),
            pos: self.pos.clone(),
            edges: self.edges.clone(),
            adj_start: self.adj_start.clone(),
            adj: self.adj.clone(),
            twin: self.twin.clone(),
            index: self.index.clone(),
            keys: self.keys.clone(),
            faces: OnceLock::new(),
            comps: OnceLock::new(),
            serial: next_serial(),
        }
    }
}

/// A number no graph had before (0 is none).
fn next_serial() -> u64 {
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// See [`Graph::lookup`].
#[derive(Clone, Copy)]
pub(crate) struct IdLookup<'a> {
    dense: Option<&'a [u32]>,
    g: &'a Graph,
}

impl IdLookup<'_> {
    /// The index of the node with id `id`, or NIL.
    #[inline]
    pub(crate) fn get(&self, id: NodeId) -> u32 {
        match self.dense {
            Some(t) => t.get(id as usize).copied().unwrap_or(NIL),
            None => self.g.index_of(id).unwrap_or(NIL),
        }
    }
}

/// After the keys of a graph: no key (a key joins two different ids, so its
/// low half differs from its high half), a stopper for the merges.
pub(crate) const KEY_END: u64 = u64::MAX;

/// A graph's edge keys: strictly increasing, then [`KEY_END`], which no
/// key before it equals. The field is private and [`EdgeKeys::new`]
/// checks this, so every `EdgeKeys` has it (the updater's merge relies on
/// it to index without bounds checks).
#[derive(Clone, Debug)]
pub(crate) struct EdgeKeys(Vec<u64>);

impl EdgeKeys {
    /// The keys (which must be strictly increasing and below [`KEY_END`]:
    /// panics otherwise), then [`KEY_END`].
    pub(crate) fn new(keys: impl IntoIterator<Item = u64>) -> EdgeKeys {
        let v: Vec<u64> = keys.into_iter().chain([KEY_END]).collect();
        // (one pass; every key, the last one included, below the next)
        assert!(
            v.windows(2).all(|w| w[0] < w[1]),
            "edge keys must be strictly increasing and below KEY_END"
        );
        EdgeKeys(v)
    }

    /// The keys, then [`KEY_END`] (never empty).
    #[inline]
    pub(crate) fn as_slice(&self) -> &[u64] {
        &self.0
    }
}

/// An undirected edge as one number: the smaller id in the high half.
#[inline]
pub(crate) fn edge_key(a: NodeId, b: NodeId) -> u64 {
    ((a.min(b) as u64) << 32) | a.max(b) as u64
}

/// A monotone stand-in for the angle of (dx, dy) in [0, 4): no trigonometry,
/// same order as `atan2` taken counter-clockwise from the +x axis.
pub(crate) fn pseudo_angle(dx: f64, dy: f64) -> f64 {
    let s = dx.abs() + dy.abs();
    if s == 0.0 || !s.is_finite() {
        return 0.0;
    }
    let p = dy / s; // in [-1, 1]
    if dx >= 0.0 {
        if p >= 0.0 {
            p
        } else {
            4.0 + p
        }
    } else {
        2.0 - p
    }
}

impl Graph {
    /// Builds a graph from nodes `(id, position)` and edges given as pairs of
    /// node ids. Fails (naming the offending node or edge by its position in
    /// the input) on a duplicate node id, a non-finite coordinate, an edge
    /// naming an unknown node, a self-loop or a repeated edge.
    pub fn new(
        nodes: impl IntoIterator<Item = (NodeId, Point)>,
        edges: impl IntoIterator<Item = (NodeId, NodeId)>,
    ) -> Result<Graph, Error> {
        let mut ids = Vec::new();
        let mut pos = Vec::new();
        for (i, (id, p)) in nodes.into_iter().enumerate() {
            if !p.x.is_finite() || !p.y.is_finite() {
                return Err(Error::NonFinite { node: i, id });
            }
            if ids.len() >= NIL as usize - 1 {
                return Err(Error::TooLarge { what: "nodes" });
            }
            ids.push(id);
            pos.push(p);
        }
        let n = ids.len();
        let max_id = ids.iter().copied().max().unwrap_or(0) as usize;
        let index = if max_id < 16 * n + 1024 {
            let mut t = vec![NIL; max_id + 1];
            for (i, &id) in ids.iter().enumerate() {
                if t[id as usize] != NIL {
                    return Err(Error::DuplicateNode { node: i, id });
                }
                t[id as usize] = i as u32;
            }
            IdIndex::Dense(t)
        } else {
            let mut m = IdTable::with_capacity(n);
            for (i, &id) in ids.iter().enumerate() {
                if !m.insert(id, i as u32) {
                    return Err(Error::DuplicateNode { node: i, id });
                }
            }
            IdIndex::Sparse(m)
        };
        let lookup = |id: NodeId| -> Option<u32> {
            match &index {
                IdIndex::Dense(t) => t.get(id as usize).copied().filter(|&v| v != NIL),
                IdIndex::Sparse(m) => m.get(id),
            }
        };
        let mut es: Vec<[u32; 2]> = Vec::new();
        for (i, (a, b)) in edges.into_iter().enumerate() {
            let ia = lookup(a).ok_or(Error::UnknownNode { edge: i, id: a })?;
            let ib = lookup(b).ok_or(Error::UnknownNode { edge: i, id: b })?;
            if ia == ib {
                return Err(Error::SelfLoop { edge: i, id: a });
            }
            if es.len() >= (NIL as usize) / 4 {
                return Err(Error::TooLarge { what: "edges" });
            }
            es.push([ia, ib]);
        }
        // duplicate detection: sort the edges by their id pairs (the sorted
        // keys are kept: the layer updater diffs two layers' edge sets with
        // them in one merge pass)
        let mut norm: Vec<(u64, u32)> = es
            .iter()
            .enumerate()
            .map(|(i, &[a, b])| (edge_key(ids[a as usize], ids[b as usize]), i as u32))
            .collect();
        norm.sort_unstable();
        for w in norm.windows(2) {
            if w[0].0 == w[1].0 {
                let i = w[0].1.max(w[1].1) as usize;
                return Err(Error::DuplicateEdge {
                    edge: i,
                    a: (w[0].0 >> 32) as NodeId,
                    b: w[0].0 as NodeId,
                });
            }
        }
        let keys = EdgeKeys::new(norm.iter().map(|&(k, _)| k));
        // CSR adjacency sorted counter-clockwise
        let mut deg = vec![0u32; n + 1];
        for &[a, b] in &es {
            deg[a as usize] += 1;
            deg[b as usize] += 1;
        }
        let mut adj_start = vec![0u32; n + 1];
        for v in 0..n {
            adj_start[v + 1] = adj_start[v] + deg[v];
        }
        let mut fill = adj_start.clone();
        let mut adj = vec![(0u32, 0u32); 2 * es.len()];
        for (e, &[a, b]) in es.iter().enumerate() {
            adj[fill[a as usize] as usize] = (b, e as u32);
            fill[a as usize] += 1;
            adj[fill[b as usize] as usize] = (a, e as u32);
            fill[b as usize] += 1;
        }
        for v in 0..n {
            let (s, t) = (adj_start[v] as usize, adj_start[v + 1] as usize);
            let pv = pos[v];
            adj[s..t].sort_by(|&(w1, _), &(w2, _)| {
                let a1 = pseudo_angle(pos[w1 as usize].x - pv.x, pos[w1 as usize].y - pv.y);
                let a2 = pseudo_angle(pos[w2 as usize].x - pv.x, pos[w2 as usize].y - pv.y);
                a1.total_cmp(&a2).then(w1.cmp(&w2))
            });
        }
        // twins: for each edge, its two entries
        let mut ent = vec![[NIL; 2]; es.len()];
        for (k, &(_, e)) in adj.iter().enumerate() {
            let slot = &mut ent[e as usize];
            if slot[0] == NIL {
                slot[0] = k as u32;
            } else {
                slot[1] = k as u32;
            }
        }
        let mut twin = vec![NIL; adj.len()];
        for &[k1, k2] in &ent {
            twin[k1 as usize] = k2;
            twin[k2 as usize] = k1;
        }
        Ok(Graph {
            ids,
            pos,
            edges: es,
            adj_start,
            adj,
            twin,
            index,
            keys,
            faces: OnceLock::new(),
            comps: OnceLock::new(),
            serial: next_serial(),
        })
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.ids.len()
    }
    /// Number of (undirected, not yet doubled) edges.
    pub fn edge_count(&self) -> usize {
        self.edges.len()
    }
    /// The nodes as `(id, position)`, in input order.
    pub fn nodes(&self) -> impl Iterator<Item = (NodeId, Point)> + '_ {
        self.ids.iter().copied().zip(self.pos.iter().copied())
    }
    /// The edges as pairs of node ids, in input order.
    pub fn edges(&self) -> impl Iterator<Item = (NodeId, NodeId)> + '_ {
        self.edges
            .iter()
            .map(|&[a, b]| (self.ids[a as usize], self.ids[b as usize]))
    }
    /// Position of the node with this id.
    pub fn position(&self, id: NodeId) -> Option<Point> {
        self.index_of(id).map(|i| self.pos[i as usize])
    }
    /// Number of neighbours of the node with this id.
    pub fn degree(&self, id: NodeId) -> Option<usize> {
        self.index_of(id).map(|i| self.deg(i))
    }
    /// Whether `a` and `b` are joined by an edge.
    pub fn has_edge(&self, a: NodeId, b: NodeId) -> bool {
        match (self.index_of(a), self.index_of(b)) {
            (Some(x), Some(y)) => self.edge_between(x, y).is_some(),
            _ => false,
        }
    }
    /// Number of connected components that have at least one edge.
    pub fn component_count(&self) -> usize {
        self.components().1
    }
    /// Ids of the nodes with exactly one neighbour (each forces a U-turn).
    pub fn leaves(&self) -> Vec<NodeId> {
        (0..self.node_count() as u32)
            .filter(|&v| self.deg(v) == 1)
            .map(|v| self.ids[v as usize])
            .collect()
    }

    /// One more than the largest id, when ids are looked up in a table.
    pub(crate) fn dense_id_bound(&self) -> Option<usize> {
        match &self.index {
            IdIndex::Dense(t) => Some(t.len()),
            IdIndex::Sparse(_) => None,
        }
    }
    /// [`Graph::index_of`] for a loop over many ids: the kind of table is
    /// chosen once, not at every look-up.
    pub(crate) fn lookup(&self) -> IdLookup<'_> {
        IdLookup {
            dense: match &self.index {
                IdIndex::Dense(t) => Some(t),
                IdIndex::Sparse(_) => None,
            },
            g: self,
        }
    }
    pub(crate) fn index_of(&self, id: NodeId) -> Option<u32> {
        match &self.index {
            IdIndex::Dense(t) => t.get(id as usize).copied().filter(|&v| v != NIL),
            IdIndex::Sparse(m) => m.get(id),
        }
    }
    #[inline]
    pub(crate) fn deg(&self, v: u32) -> usize {
        (self.adj_start[v as usize + 1] - self.adj_start[v as usize]) as usize
    }
    #[inline]
    pub(crate) fn nbrs(&self, v: u32) -> &[(u32, u32)] {
        &self.adj[self.adj_start[v as usize] as usize..self.adj_start[v as usize + 1] as usize]
    }
    /// The edge joining internal nodes `a` and `b`, if any (O(deg a)).
    #[inline]
    pub(crate) fn edge_between(&self, a: u32, b: u32) -> Option<u32> {
        self.nbrs(a).iter().find(|&&(w, _)| w == b).map(|&(_, e)| e)
    }
    pub(crate) fn len(&self, a: u32, b: u32) -> f64 {
        self.pos[a as usize].dist(self.pos[b as usize])
    }

    /// Component label of every node (`NIL` for isolated nodes) and the
    /// number of components with edges.
    pub(crate) fn components(&self) -> (&[u32], usize) {
        let c = self.comps.get_or_init(|| self.compute_components());
        (&c.0, c.1)
    }

    /// Whether `other` is the same drawing: same ids, positions and edges in
    /// the same order (then it has the same cells).
    pub(crate) fn same_drawing(&self, other: &Graph) -> bool {
        self.ids == other.ids && self.pos == other.pos && self.edges == other.edges
    }

    fn compute_components(&self) -> (Vec<u32>, usize) {
        let n = self.node_count();
        let mut comp = vec![NIL; n];
        let mut count = 0u32;
        let mut stack = Vec::new();
        for s in 0..n as u32 {
            if comp[s as usize] != NIL || self.deg(s) == 0 {
                continue;
            }
            comp[s as usize] = count;
            stack.push(s);
            while let Some(v) = stack.pop() {
                for &(w, _) in self.nbrs(v) {
                    if comp[w as usize] == NIL {
                        comp[w as usize] = count;
                        stack.push(w);
                    }
                }
            }
            count += 1;
        }
        (comp, count as usize)
    }

    /// The node with edges nearest to `p` (ties: lowest index): what
    /// [`Graph::nearest`] gives when every node is accepted.
    #[cfg(test)]
    pub(crate) fn nearest_any(&self, p: Point) -> Option<u32> {
        let mut best = (f64::INFINITY, NIL);
        for (v, (q, w)) in self.pos.iter().zip(self.adj_start.windows(2)).enumerate() {
            let d = q.dist2(p);
            if (d < best.0 || best.1 == NIL) && w[1] > w[0] {
                best = (d, v as u32);
            }
        }
        (best.1 != NIL).then_some(best.1)
    }

    /// The node with edges nearest to `p` among those accepted by `ok`
    /// (ties: lowest index).
    pub(crate) fn nearest(&self, p: Point, ok: impl Fn(u32) -> bool) -> Option<u32> {
        let mut best: Option<(f64, u32)> = None;
        for v in 0..self.node_count() as u32 {
            if self.deg(v) == 0 || !ok(v) {
                continue;
            }
            let d = self.pos[v as usize].dist2(p);
            if !matches!(best, Some((bd, _)) if d >= bd) {
                best = Some((d, v));
            }
        }
        best.map(|(_, v)| v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(ids: &[u32]) -> Vec<(NodeId, Point)> {
        ids.iter()
            .map(|&i| (i, Point::new(i as f64, (i * i) as f64)))
            .collect()
    }

    #[test]
    fn rejects_bad_input_naming_the_place() {
        assert_eq!(
            Graph::new(pts(&[0, 1, 1]), []).unwrap_err(),
            Error::DuplicateNode { node: 2, id: 1 }
        );
        assert_eq!(
            Graph::new(pts(&[0, 1]), [(0, 1), (1, 7)]).unwrap_err(),
            Error::UnknownNode { edge: 1, id: 7 }
        );
        assert_eq!(
            Graph::new(pts(&[0, 1]), [(1, 1)]).unwrap_err(),
            Error::SelfLoop { edge: 0, id: 1 }
        );
        assert_eq!(
            Graph::new(pts(&[0, 1, 2]), [(0, 1), (1, 2), (1, 0)]).unwrap_err(),
            Error::DuplicateEdge {
                edge: 2,
                a: 0,
                b: 1
            }
        );
        assert_eq!(
            Graph::new([(5, Point::new(f64::NAN, 0.0))], []).unwrap_err(),
            Error::NonFinite { node: 0, id: 5 }
        );
    }

    #[test]
    fn sparse_ids_work() {
        let g = Graph::new(
            [
                (4_000_000_000, Point::new(0.0, 0.0)),
                (7, Point::new(1.0, 0.0)),
            ],
            [(7, 4_000_000_000)],
        )
        .unwrap();
        assert!(g.has_edge(4_000_000_000, 7));
        assert_eq!(g.degree(7), Some(1));
        assert_eq!(g.leaves().len(), 2);
    }

    #[test]
    fn adjacency_is_counter_clockwise() {
        // centre 0 with neighbours E(1), N(2), W(3), S(4), NE(5)
        let g = Graph::new(
            [
                (0, Point::new(0.0, 0.0)),
                (1, Point::new(1.0, 0.0)),
                (2, Point::new(0.0, 1.0)),
                (3, Point::new(-1.0, 0.0)),
                (4, Point::new(0.0, -1.0)),
                (5, Point::new(1.0, 1.0)),
            ],
            [(0, 3), (0, 2), (0, 4), (0, 1), (0, 5)],
        )
        .unwrap();
        let order: Vec<u32> = g.nbrs(0).iter().map(|&(w, _)| g.ids[w as usize]).collect();
        assert_eq!(order, vec![1, 5, 2, 3, 4]);
        // twins point back
        for (k, &(w, e)) in g.adj.iter().enumerate() {
            let t = g.twin[k] as usize;
            assert_eq!(g.adj[t].1, e);
            assert_ne!(g.adj[t].0, w);
        }
    }

    #[test]
    fn pseudo_angle_is_monotone() {
        let mut last = -1.0;
        for i in 0..360 {
            let a = (i as f64).to_radians();
            let p = pseudo_angle(a.cos(), a.sin());
            assert!(p > last, "{i}: {p} <= {last}");
            last = p;
        }
    }
}
