//! Graph generators for tests and benchmarks: square grids (what the
//! planner produces for grid cells), perturbed grids with merged cells (a
//! stand-in for random Voronoi sections: irregular planar cells, nodes of
//! degree 2 to 4), and random connected graphs. All are deterministic in
//! their seed.

use crate::graph::{Graph, NodeId, Point};

/// The SplitMix64 generator (Steele, Lea and Flood 2014) on its raw state:
/// tiny, and the same numbers on every platform. The planner's random
/// cell sites use it too.
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// A small deterministic generator for the graph generators: SplitMix64
/// started from the seed mixed with the golden ratio.
#[derive(Clone, Debug)]
pub struct Rng(SplitMix64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(SplitMix64(seed ^ 0x9E37_79B9_7F4A_7C15))
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }
    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        self.0.next_f64()
    }
    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

/// Node id of grid corner (row, column) in an n x n cell grid.
pub fn grid_id(n: usize, r: usize, c: usize) -> NodeId {
    (r * (n + 1) + c) as NodeId
}

/// The square grid of n x n unit cells: (n+1)^2 nodes with ids
/// `row * (n + 1) + column` at (column, row), 2n(n+1) edges.
pub fn grid(n: usize) -> Graph {
    let (nodes, edges) = grid_parts(n, 0.0, 0);
    Graph::new(nodes, edges).expect("a grid is a simple graph")
}

/// The n x n grid with the k x k block of cells at the origin corner merged
/// into one cell (its inner edges removed, the now degree-2 corner kept) —
/// a local change like the one a moving boundary makes between layers.
pub fn grid_merged(n: usize, k: usize) -> Graph {
    let (nodes, mut edges) = grid_parts(n, 0.0, 0);
    let k = k.min(n);
    let inner = |id: NodeId| {
        let (r, c) = (id as usize / (n + 1), id as usize % (n + 1));
        (r, c)
    };
    edges.retain(|&(a, b)| {
        let ((ra, ca), (rb, cb)) = (inner(a), inner(b));
        // an edge strictly inside the block: both ends in the block, not on its rim
        let in_block = |r: usize, c: usize| r <= k && c <= k;
        let on_rim = |r1: usize, c1: usize, r2: usize, c2: usize| {
            (r1 == 0 && r2 == 0)
                || (c1 == 0 && c2 == 0)
                || (r1 == k && r2 == k)
                || (c1 == k && c2 == k)
        };
        !(in_block(ra, ca) && in_block(rb, cb) && !on_rim(ra, ca, rb, cb))
    });
    let used: std::collections::BTreeSet<NodeId> =
        edges.iter().flat_map(|&(a, b)| [a, b]).collect();
    let nodes: Vec<(NodeId, Point)> = nodes.into_iter().filter(|n| used.contains(&n.0)).collect();
    Graph::new(nodes, edges).expect("a subgraph of a grid is simple")
}

/// A layer of a grid-celled disc, like a sphere sliced with square cells:
/// the n x n grid centred on the origin, clipped to the disc of radius
/// `radius`. Grid corners inside keep their grid ids; where a grid edge
/// leaves the disc a boundary node is put on the circle with id
/// (n + 1)^2 + that grid edge's index, a topological identity
/// that persists (while it moves) from layer to layer as long as the circle
/// crosses the same grid edge; boundary nodes are joined around the circle.
pub fn disc_grid(n: usize, radius: f64) -> Graph {
    let (gnodes, gedges) = grid_parts(n, 0.0, 0);
    let h = n as f64 / 2.0;
    let pos = |id: NodeId| {
        let p = gnodes[id as usize].1;
        Point::new(p.x - h, p.y - h)
    };
    let inside = |p: Point| p.x * p.x + p.y * p.y < radius * radius;
    let mut nodes: Vec<(NodeId, Point)> = Vec::new();
    for &(id, _) in &gnodes {
        if inside(pos(id)) {
            nodes.push((id, pos(id)));
        }
    }
    let mut edges = Vec::new();
    let mut ring: Vec<(f64, NodeId)> = Vec::new();
    for (i, &(a, b)) in gedges.iter().enumerate() {
        let (pa, pb) = (pos(a), pos(b));
        match (inside(pa), inside(pb)) {
            (true, true) => edges.push((a, b)),
            (true, false) | (false, true) => {
                let (pi, po, ai) = if inside(pa) { (pa, pb, a) } else { (pb, pa, b) };
                // the circle's crossing of segment pi -> po
                let (dx, dy) = (po.x - pi.x, po.y - pi.y);
                let qa = dx * dx + dy * dy;
                let qb = 2.0 * (pi.x * dx + pi.y * dy);
                let qc = pi.x * pi.x + pi.y * pi.y - radius * radius;
                let t = (-qb + (qb * qb - 4.0 * qa * qc).max(0.0).sqrt()) / (2.0 * qa);
                let q = Point::new(pi.x + t * dx, pi.y + t * dy);
                let id = ((n + 1) * (n + 1) + i) as NodeId;
                nodes.push((id, q));
                edges.push((ai, id));
                ring.push((q.y.atan2(q.x), id));
            }
            (false, false) => {}
        }
    }
    ring.sort_by(|a, b| a.0.total_cmp(&b.0));
    if ring.len() >= 3 {
        for k in 0..ring.len() {
            edges.push((ring[k].1, ring[(k + 1) % ring.len()].1));
        }
    }
    Graph::new(nodes, edges).expect("a clipped grid is simple")
}

type Parts = (Vec<(NodeId, Point)>, Vec<(NodeId, NodeId)>);

fn grid_parts(n: usize, jitter: f64, seed: u64) -> Parts {
    let mut rng = Rng::new(seed);
    let mut nodes = Vec::new();
    for r in 0..=n {
        for c in 0..=n {
            let (mut x, mut y) = (c as f64, r as f64);
            if jitter > 0.0 && r > 0 && r < n && c > 0 && c < n {
                x += (rng.f64() - 0.5) * 2.0 * jitter;
                y += (rng.f64() - 0.5) * 2.0 * jitter;
            }
            nodes.push((grid_id(n, r, c), Point::new(x, y)));
        }
    }
    let mut edges = Vec::new();
    for r in 0..=n {
        for c in 0..=n {
            if c < n {
                edges.push((grid_id(n, r, c), grid_id(n, r, c + 1)));
            }
            if r < n {
                edges.push((grid_id(n, r, c), grid_id(n, r + 1, c)));
            }
        }
    }
    (nodes, edges)
}

/// A random planar subdivision of the square [0, n]^2 into irregular cells:
/// an n x n grid whose inner corners are moved by up to 0.3 and from which
/// about `n * n / 4` random inner edges are removed (merging two cells each;
/// an edge is only removed while both its ends keep at least two
/// neighbours, so the graph stays connected, planar, with minimum degree 2
/// and 2-edge-connected). Node ids are the grid's.
pub fn random_planar(n: usize, seed: u64) -> Graph {
    let (nodes, mut edges) = grid_parts(n, 0.3, seed);
    let mut rng = Rng::new(seed.wrapping_add(1));
    let is_boundary = |id: NodeId| {
        let (r, c) = (id as usize / (n + 1), id as usize % (n + 1));
        r == 0 || c == 0 || r == n || c == n
    };
    let mut deg = vec![0usize; (n + 1) * (n + 1)];
    for &(a, b) in &edges {
        deg[a as usize] += 1;
        deg[b as usize] += 1;
    }
    let target = n * n / 4;
    let mut removed = 0;
    let mut tries = 0;
    while removed < target && tries < 20 * target + 20 {
        tries += 1;
        let i = rng.below(edges.len());
        let (a, b) = edges[i];
        // inner edges only (an edge with both ends on the boundary may lie on it)
        if is_boundary(a) && is_boundary(b) {
            continue;
        }
        if deg[a as usize] < 3 || deg[b as usize] < 3 {
            continue;
        }
        // removing an edge between two distinct faces keeps connectivity; in a
        // planar graph that is exactly a non-bridge, checked here directly
        let rest: Vec<(NodeId, NodeId)> = edges
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, &e)| e)
            .collect();
        if !connected_without_bridges(&nodes, &rest) {
            continue;
        }
        edges = rest;
        deg[a as usize] -= 1;
        deg[b as usize] -= 1;
        removed += 1;
    }
    Graph::new(nodes, edges).expect("a subgraph of a grid is simple")
}

fn connected_without_bridges(nodes: &[(NodeId, Point)], edges: &[(NodeId, NodeId)]) -> bool {
    let g = match Graph::new(nodes.iter().copied(), edges.iter().copied()) {
        Ok(g) => g,
        Err(_) => return false,
    };
    g.component_count() == 1 && bridges(&g) == 0
}

/// Number of bridges (edges whose removal disconnects their component).
pub fn bridges(g: &Graph) -> usize {
    // iterative Tarjan lowlink
    let n = g.node_count();
    let mut disc = vec![u32::MAX; n];
    let mut low = vec![0u32; n];
    let mut t = 0u32;
    let mut count = 0;
    for s in 0..n as u32 {
        if disc[s as usize] != u32::MAX {
            continue;
        }
        // stack of (node, parent edge, next adjacency position)
        let mut st: Vec<(u32, u32, usize)> = vec![(s, u32::MAX, 0)];
        disc[s as usize] = t;
        low[s as usize] = t;
        t += 1;
        while let Some(&mut (v, pe, ref mut i)) = st.last_mut() {
            let nb = g.nbrs(v);
            if *i < nb.len() {
                let (w, e) = nb[*i];
                *i += 1;
                if e == pe {
                    continue;
                }
                if disc[w as usize] == u32::MAX {
                    disc[w as usize] = t;
                    low[w as usize] = t;
                    t += 1;
                    st.push((w, e, 0));
                } else {
                    low[v as usize] = low[v as usize].min(disc[w as usize]);
                }
            } else {
                st.pop();
                if let Some(&(p, _, _)) = st.last() {
                    low[p as usize] = low[p as usize].min(low[v as usize]);
                    if low[v as usize] > disc[p as usize] {
                        count += 1;
                    }
                }
            }
        }
    }
    count
}

/// A random connected graph: `n` nodes at random positions in the unit
/// square (ids 0..n), a random spanning tree plus `extra` random further
/// edges (repeats skipped).
pub fn random_connected(n: usize, extra: usize, seed: u64) -> Graph {
    let mut rng = Rng::new(seed);
    let nodes: Vec<(NodeId, Point)> = (0..n)
        .map(|i| (i as NodeId, Point::new(rng.f64(), rng.f64())))
        .collect();
    let mut set = std::collections::BTreeSet::new();
    for i in 1..n {
        let j = rng.below(i);
        set.insert((j as NodeId, i as NodeId));
    }
    if n >= 2 {
        for _ in 0..extra {
            let a = rng.below(n);
            let b = rng.below(n);
            if a != b {
                set.insert((a.min(b) as NodeId, a.max(b) as NodeId));
            }
        }
    }
    Graph::new(nodes, set).expect("generated edges are simple")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_layers_keep_boundary_ids() {
        let a = disc_grid(20, 8.0);
        let b = disc_grid(20, 7.98);
        assert_eq!(a.component_count(), 1);
        let shared = a
            .nodes()
            .filter(|&(id, _)| b.position(id).is_some())
            .count();
        assert!(
            shared > a.node_count() * 9 / 10,
            "{shared} of {}",
            a.node_count()
        );
        assert!(a.nodes().all(|(id, _)| a.degree(id).unwrap() >= 2));
    }

    #[test]
    fn merged_corner() {
        let g = grid_merged(4, 2);
        // 4 inner edges of the 2 x 2 block and its centre node are gone
        assert_eq!(g.edge_count(), grid(4).edge_count() - 4);
        assert_eq!(g.node_count(), 25 - 1);
        assert!(g.nodes().all(|(id, _)| g.degree(id).unwrap() >= 2));
    }

    #[test]
    fn grid_counts() {
        let g = grid(3);
        assert_eq!(g.node_count(), 16);
        assert_eq!(g.edge_count(), 24);
        assert_eq!(bridges(&g), 0);
    }

    #[test]
    fn random_planar_is_2_edge_connected_with_min_degree_2() {
        for seed in 0..5 {
            let g = random_planar(8, seed);
            assert_eq!(g.component_count(), 1);
            assert_eq!(bridges(&g), 0);
            assert!(g.nodes().all(|(id, _)| g.degree(id).unwrap() >= 2));
            assert!(g.edge_count() < grid(8).edge_count());
        }
    }

    #[test]
    fn bridges_of_a_path_and_a_cycle() {
        let p = random_connected(6, 0, 1); // a tree
        assert_eq!(bridges(&p), 5);
    }
}

/// The graphs of the thesis's worked examples, reconstructed from the text
/// (the figures are not in the text; positions are chosen to give a planar
/// drawing with the cells the text names).
pub mod thesis {
    use super::*;

    fn build(nodes: &[(NodeId, f64, f64)], edges: &[(NodeId, NodeId)]) -> Graph {
        Graph::new(
            nodes.iter().map(|&(i, x, y)| (i, Point::new(x, y))),
            edges.iter().copied(),
        )
        .expect("fixture is simple")
    }

    /// Figure 3.1: the edges of its path 8-2-1-0-4-0-1-2-3-5-9-8-9-5-3-4-7-4-3-2-8
    /// (two cells 2-1-0-4-3 and 2-3-5-9-8 and a spur 4-7; there is no node 6).
    pub fn figure_3_1() -> Graph {
        build(
            &[
                (0, 0.0, 0.0),
                (1, 0.0, 2.0),
                (2, 1.5, 3.0),
                (3, 2.5, 2.0),
                (4, 2.0, 0.5),
                (5, 4.0, 1.5),
                (7, 2.0, -1.0),
                (8, 2.5, 4.0),
                (9, 4.0, 3.0),
            ],
            &[
                (8, 2),
                (2, 1),
                (1, 0),
                (0, 4),
                (4, 3),
                (4, 7),
                (2, 3),
                (3, 5),
                (5, 9),
                (9, 8),
            ],
        )
    }

    /// Section 3.2: the edges of the converted path
    /// 8-9-8-2-1-2-3-4-3-9-5-4-5-6-7-0-4-0-1-0-7-6-5-9-3-2-8; cells
    /// 0-1-2-3-4, 3-4-5-9, 0-4-5-6-7, 2-3-9-8 and the boundary.
    pub fn converter_example() -> Graph {
        build(
            &[
                (0, 0.0, 0.0),
                (1, 0.0, 2.0),
                (2, 1.5, 3.0),
                (3, 2.5, 2.0),
                (4, 2.0, 0.5),
                (5, 4.0, 1.0),
                (6, 4.0, -1.0),
                (7, 1.0, -1.5),
                (8, 2.5, 4.0),
                (9, 4.0, 3.0),
            ],
            &[
                (8, 9),
                (2, 8),
                (1, 2),
                (2, 3),
                (3, 4),
                (3, 9),
                (5, 9),
                (4, 5),
                (5, 6),
                (6, 7),
                (0, 7),
                (0, 4),
                (0, 1),
            ],
        )
    }

    /// Two unit squares side by side: 0 (0,0), 1 (1,0), 2 (2,0) below,
    /// 3 (0,1), 4 (1,1), 5 (2,1) above; cells A = 0-1-4-3, B = 1-2-5-4 and
    /// the boundary. Used for hand-traced checks.
    pub fn two_squares() -> Graph {
        build(
            &[
                (0, 0.0, 0.0),
                (1, 1.0, 0.0),
                (2, 2.0, 0.0),
                (3, 0.0, 1.0),
                (4, 1.0, 1.0),
                (5, 2.0, 1.0),
            ],
            &[(0, 1), (1, 2), (3, 4), (4, 5), (0, 3), (1, 4), (2, 5)],
        )
    }

    /// Section 3.3, Figure 3.3a / Table 3.1, layer 0: cells a = 0,1,2,
    /// b = 0,1,3, c = 1,2,3 in a circle; node 1 inside, 0, 2, 3 on the rim.
    pub fn layer0() -> Graph {
        build(
            &[
                (0, 0.0, 10.0),
                (1, 0.0, 0.0),
                (2, -8.66, -5.0),
                (3, 8.66, -5.0),
            ],
            &[(0, 1), (1, 2), (1, 3), (0, 2), (2, 3), (3, 0)],
        )
    }

    /// Section 3.3, layer 1: cells a = 0,1,2 (unchanged), b = 0,1,4,5,
    /// c = 1,2,3,4, d = 3,4,5; node 3 has moved, 4 and 5 are new.
    pub fn layer1() -> Graph {
        build(
            &[
                (0, 0.0, 10.0),
                (1, -1.0, 0.0),
                (2, -8.66, -5.0),
                (3, 5.0, -8.66),
                (4, 4.0, -2.0),
                (5, 9.4, 3.4),
            ],
            &[
                (0, 1),
                (1, 2),
                (0, 2),
                (1, 4),
                (4, 5),
                (0, 5),
                (2, 3),
                (3, 4),
                (3, 5),
            ],
        )
    }
}
