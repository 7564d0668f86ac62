//! One layer's planar graph: the cell diagram overlaid with the section.
//!
//! The graph is built as an arrangement of two sets of segments whose
//! provenance is known: diagram edges (a cell pair) and section edges (a
//! source id). Crossings are found with exact orientation predicates and a
//! consistent tie rule ([`crate::geom::diagram_point_left`]: the section
//! moved by an infinitesimal translation against the diagram); which diagram vertices
//! lie inside the solid follows by parity along the diagram edges, starting
//! from the grown box (always outside). Every node of the result is named
//! topologically ([`NodeKey`]), which is what a polygon-clipping crate
//! cannot give back (its output vertices carry no provenance), so the
//! overlay is done here; `i_overlay` cross-checks it in the tests.

use crate::cells::{is_side, Cells, Diagram, VKey};
use crate::geom::{crosses, intersect, left_or_on, winding, Pt};
use crate::solid::Section;
use crate::PlanError;
use rustc_hash::FxHashMap as HashMap;

/// The topological name of a node, stable from layer to layer while the
/// configuration that makes it lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NodeKey {
    /// An inner corner: the cells meeting there.
    Vertex(VKey),
    /// A diagram edge (cells `lo < hi`) crossing section edge `edge`.
    Cross { lo: u32, hi: u32, edge: u64 },
    /// A vertex of the section outline (its source id).
    Ring(u64),
    /// A vertex of a perimeter shell (its source id).
    Shell(u64),
}

/// What an edge of the layer graph is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EdgeKind {
    /// A piece of the wall between two cells; `left` is on the left of `a -> b`.
    Cell { left: u32, right: u32 },
    /// A piece of the section outline, `a -> b` running along the ring
    /// (solid on the left).
    Boundary { edge: u64 },
    /// A piece of a perimeter shell (solid on both sides).
    Shell { edge: u64 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GEdge {
    pub a: u32,
    pub b: u32,
    pub kind: EdgeKind,
}

/// The boundary cycle of one piece of a cell (counter-clockwise, node indices).
#[derive(Clone, Debug, PartialEq)]
pub struct CellCycle {
    pub cell: u32,
    pub nodes: Vec<u32>,
}

/// A layer's graph. Node indices are positions in `nodes`.
#[derive(Clone, Debug, Default)]
pub struct LayerGraph {
    pub z: f64,
    pub nodes: Vec<(NodeKey, Pt)>,
    pub edges: Vec<GEdge>,
    pub cells: Vec<CellCycle>,
}

struct Seg {
    p: Pt,
    q: Pt,
    na: u32,
    nb: u32,
    edge: u64,
    /// A shell segment: splits the walls it crosses but is not a border of
    /// the solid (does not change insideness).
    shell: bool,
}

/// Uniform grid over the section's box, listing the segments touching each bin.
struct Bins {
    lo: Pt,
    inv: f64,
    n: usize,
    bins: Vec<Vec<u32>>,
}

impl Bins {
    fn new(segs: &[Seg]) -> Bins {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for s in segs {
            for p in [s.p, s.q] {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        let n = ((segs.len() as f64).sqrt() as usize).clamp(1, 256);
        let size = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9) * (1.0 + 1e-9);
        let inv = n as f64 / size;
        let mut b = Bins {
            lo,
            inv,
            n,
            bins: vec![Vec::new(); n * n],
        };
        for (i, s) in segs.iter().enumerate() {
            let (x0, x1, y0, y1) = b.range(s.p, s.q);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    b.bins[y * n + x].push(i as u32);
                }
            }
        }
        b
    }
    fn cell(&self, v: f64, k: usize) -> usize {
        (((v - self.lo[k]) * self.inv).floor().max(0.0) as usize).min(self.n - 1)
    }
    fn range(&self, p: Pt, q: Pt) -> (usize, usize, usize, usize) {
        let (x0, x1) = (self.cell(p[0].min(q[0]), 0), self.cell(p[0].max(q[0]), 0));
        let (y0, y1) = (self.cell(p[1].min(q[1]), 1), self.cell(p[1].max(q[1]), 1));
        (x0, x1, y0, y1)
    }
}

/// Builds the layer graph of `section` cut by `diagram` (made by `cells` at
/// the same height).
pub fn build(section: &Section, diagram: &Diagram, cells: &Cells) -> Result<LayerGraph, PlanError> {
    let mut g = LayerGraph {
        z: section.z,
        ..Default::default()
    };
    // 1. section outline: nodes and segments
    let mut segs: Vec<Seg> = Vec::new();
    let rings = section.rings.iter().map(|r| (r, false));
    for (ring, shell) in rings.chain(section.shells.iter().map(|r| (r, true))) {
        let n = ring.pts.len();
        let base = g.nodes.len() as u32;
        for k in 0..n {
            let key = if shell {
                NodeKey::Shell(ring.vertex_ids[k])
            } else {
                NodeKey::Ring(ring.vertex_ids[k])
            };
            g.nodes.push((key, ring.pts[k]));
        }
        for k in 0..n {
            segs.push(Seg {
                p: ring.pts[k],
                q: ring.pts[(k + 1) % n],
                na: base + k as u32,
                nb: base + ((k + 1) % n) as u32,
                edge: ring.edge_ids[k],
                shell,
            });
        }
    }
    if segs.is_empty() {
        return Ok(g);
    }
    let bins = Bins::new(&segs);
    // 2. crossings of every diagram edge: (t along edge, segment, u, point)
    let mut stamp = vec![u32::MAX; segs.len()];
    let mut crossings: Vec<Vec<(f64, u32, f64, Pt)>> = Vec::with_capacity(diagram.edges.len());
    for (ei, e) in diagram.edges.iter().enumerate() {
        let p = diagram.verts[e.a as usize].1;
        let q = diagram.verts[e.b as usize].1;
        let mut xs = Vec::new();
        let outside_box = p[0].max(q[0]) < bins.lo[0]
            || p[1].max(q[1]) < bins.lo[1]
            || p[0].min(q[0]) > bins.lo[0] + bins.n as f64 / bins.inv
            || p[1].min(q[1]) > bins.lo[1] + bins.n as f64 / bins.inv;
        if !outside_box {
            let (x0, x1, y0, y1) = bins.range(p, q);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    for &si in &bins.bins[y * bins.n + x] {
                        if stamp[si as usize] == ei as u32 {
                            continue;
                        }
                        stamp[si as usize] = ei as u32;
                        let s = &segs[si as usize];
                        if crosses(p, q, s.p, s.q) {
                            let (pt, t, u) = intersect(p, q, s.p, s.q);
                            xs.push((t, si, u, pt));
                        }
                    }
                }
            }
            xs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        }
        crossings.push(xs);
    }
    // 3. which diagram vertices are inside: parity from the box
    let nv = diagram.verts.len();
    let mut inside: Vec<Option<bool>> = vec![None; nv];
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (ei, e) in diagram.edges.iter().enumerate() {
        adj[e.a as usize].push(ei as u32);
        adj[e.b as usize].push(ei as u32);
    }
    let mut queue: Vec<u32> = Vec::new();
    for (v, (k, _)) in diagram.verts.iter().enumerate() {
        if k.iter().any(|&l| is_side(l)) {
            inside[v] = Some(false);
            queue.push(v as u32);
        }
    }
    let rings: Vec<&[Pt]> = section.rings.iter().map(|r| r.pts.as_slice()).collect();
    let mut head = 0;
    loop {
        while head < queue.len() {
            let v = queue[head] as usize;
            head += 1;
            let iv = inside[v].unwrap_or(false);
            for &ei in &adj[v] {
                let e = diagram.edges[ei as usize];
                let w = if e.a as usize == v { e.b } else { e.a } as usize;
                if inside[w].is_none() {
                    let flips = crossings[ei as usize]
                        .iter()
                        .filter(|x| !segs[x.1 as usize].shell)
                        .count();
                    inside[w] = Some(iv ^ (flips % 2 == 1));
                    queue.push(w as u32);
                }
            }
        }
        // a component with no box vertex: locate one vertex directly
        match inside.iter().position(|x| x.is_none()) {
            Some(v) => {
                inside[v] = Some(winding(&rings, diagram.verts[v].1) != 0);
                queue.push(v as u32);
            }
            None => break,
        }
    }
    // 4. nodes for inside diagram vertices
    let mut vnode = vec![u32::MAX; nv];
    for v in 0..nv {
        if inside[v] == Some(true) {
            vnode[v] = g.nodes.len() as u32;
            g.nodes
                .push((NodeKey::Vertex(diagram.verts[v].0), diagram.verts[v].1));
        }
    }
    // 5. pieces of diagram edges; crossing nodes
    let mut on_seg: Vec<Vec<(f64, u32)>> = vec![Vec::new(); segs.len()];
    for (ei, e) in diagram.edges.iter().enumerate() {
        let xs = &crossings[ei];
        if xs.is_empty() && inside[e.a as usize] != Some(true) {
            continue;
        }
        let (lo, hi) = (e.left.min(e.right), e.left.max(e.right));
        let mut state = inside[e.a as usize] == Some(true);
        let mut prev = vnode[e.a as usize];
        for &(_, si, u, pt) in xs {
            let s = &segs[si as usize];
            let n = g.nodes.len() as u32;
            g.nodes.push((
                NodeKey::Cross {
                    lo,
                    hi,
                    edge: s.edge,
                },
                pt,
            ));
            on_seg[si as usize].push((u, n));
            if state {
                g.edges.push(GEdge {
                    a: prev,
                    b: n,
                    kind: EdgeKind::Cell {
                        left: e.left,
                        right: e.right,
                    },
                });
            }
            if !s.shell {
                state = !state;
            }
            prev = n;
        }
        if state {
            g.edges.push(GEdge {
                a: prev,
                b: vnode[e.b as usize],
                kind: EdgeKind::Cell {
                    left: e.left,
                    right: e.right,
                },
            });
        }
    }
    // 6. pieces of the section outline
    for (si, s) in segs.iter().enumerate() {
        let mut pts = std::mem::take(&mut on_seg[si]);
        pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut prev = s.na;
        for (_, n) in pts.into_iter().chain(std::iter::once((1.0, s.nb))) {
            g.edges.push(GEdge {
                a: prev,
                b: n,
                kind: if s.shell {
                    EdgeKind::Shell { edge: s.edge }
                } else {
                    EdgeKind::Boundary { edge: s.edge }
                },
            });
            prev = n;
        }
    }
    // (cannot happen with the tie rule of `geom`: every wall piece that
    // is inside ends at a node; refused rather than trusted)
    let n = g.nodes.len();
    if g.edges
        .iter()
        .any(|e| e.a as usize >= n || e.b as usize >= n)
    {
        return Err(PlanError::Invalid(format!(
            "layer z={}: the section and the cell walls could not be overlaid (a wall piece has no end node)",
            g.z
        )));
    }
    g.cells = trace_cells(&g, cells);
    Ok(g)
}

/// Traces the faces of the graph and keeps those inside the solid, each
/// named by its cell.
fn trace_cells(g: &LayerGraph, cells: &Cells) -> Vec<CellCycle> {
    let n = g.nodes.len();
    // half-edge 2e = a->b, 2e+1 = b->a
    let mut out: Vec<Vec<(f64, u32)>> = vec![Vec::new(); n];
    for (ei, e) in g.edges.iter().enumerate() {
        let (pa, pb) = (g.nodes[e.a as usize].1, g.nodes[e.b as usize].1);
        out[e.a as usize].push(((pb[1] - pa[1]).atan2(pb[0] - pa[0]), 2 * ei as u32));
        out[e.b as usize].push(((pa[1] - pb[1]).atan2(pa[0] - pb[0]), 2 * ei as u32 + 1));
    }
    // position of each half-edge in its origin's CCW list
    let mut pos = vec![(0u32, 0u32); 2 * g.edges.len()];
    for (v, list) in out.iter_mut().enumerate() {
        list.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (k, &(_, h)) in list.iter().enumerate() {
            pos[h as usize] = (v as u32, k as u32);
        }
    }
    let head = |h: u32| {
        let e = g.edges[(h / 2) as usize];
        if h & 1 == 0 {
            e.b
        } else {
            e.a
        }
    };
    let mut seen = vec![false; 2 * g.edges.len()];
    let mut res = Vec::new();
    for h0 in 0..2 * g.edges.len() as u32 {
        if seen[h0 as usize] {
            continue;
        }
        let mut cyc = Vec::new();
        let mut solid = false;
        let mut cell = None;
        let mut h = h0;
        loop {
            seen[h as usize] = true;
            let e = g.edges[(h / 2) as usize];
            let fwd = h & 1 == 0;
            cyc.push(if fwd { e.a } else { e.b });
            match e.kind {
                EdgeKind::Cell { left, right } => {
                    solid = true;
                    cell.get_or_insert(if fwd { left } else { right });
                }
                EdgeKind::Boundary { .. } => solid |= fwd,
                EdgeKind::Shell { .. } => solid = true,
            }
            // next: at the head, the half-edge just clockwise of the twin
            let v = head(h) as usize;
            let (_, k) = pos[(h ^ 1) as usize];
            let list = &out[v];
            let k = if k == 0 {
                list.len() - 1
            } else {
                k as usize - 1
            };
            h = list[k].1;
            if h == h0 || seen[h as usize] {
                break;
            }
        }
        if solid {
            let cell = cell.unwrap_or_else(|| cells.owner(g.nodes[cyc[0] as usize].1, g.z));
            res.push(CellCycle { cell, nodes: cyc });
        }
    }
    res.sort_by_key(|c| c.cell);
    res
}

/// Whether `p` is inside the section (non-zero winding).
pub fn inside_section(section: &Section, p: Pt) -> bool {
    let rings: Vec<&[Pt]> = section.rings.iter().map(|r| r.pts.as_slice()).collect();
    winding(&rings, p) != 0
}

/// Compact node numbers, stable over a print: a node keeps its number while
/// its [`NodeKey`] is present on consecutive layers. A new key gets the
/// lowest number used neither on this layer nor on the previous one, so a
/// number is never handed to a different node on the very next layer (the
/// updater compares layer n and n+1 by numbers) but vanished numbers are
/// reused soon after, keeping corner lines short.
#[derive(Clone, Debug, Default)]
pub struct Numbering {
    prev: HashMap<NodeKey, u32>,
    prev_used: Vec<bool>,
}

impl Numbering {
    pub fn new() -> Numbering {
        Numbering::default()
    }

    /// Numbers for this layer's keys (in the same order).
    pub fn assign(&mut self, keys: &[NodeKey]) -> Vec<u32> {
        let mut num = vec![u32::MAX; keys.len()];
        let mut used = vec![false; keys.len() + self.prev_used.len()];
        for (i, k) in keys.iter().enumerate() {
            if let Some(&n) = self.prev.get(k) {
                num[i] = n;
                used[n as usize] = true;
            }
        }
        let mut cur = 0usize;
        for n in num.iter_mut() {
            if *n == u32::MAX {
                while used[cur] || self.prev_used.get(cur).copied().unwrap_or(false) {
                    cur += 1;
                }
                *n = cur as u32;
                used[cur] = true;
            }
        }
        while used.last() == Some(&false) {
            used.pop();
        }
        self.prev = keys.iter().copied().zip(num.iter().copied()).collect();
        self.prev_used = used;
        num
    }
}

/// Checks that `p` is on the solid side of the directed segment (used by tests).
pub fn left_of(a: Pt, b: Pt, p: Pt) -> bool {
    left_or_on(a, b, p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cells::CellSpec;
    use crate::solid::Solid;

    fn layer(solid: &Solid, spec: &CellSpec, z: f64) -> LayerGraph {
        let b = solid.bbox();
        let cells = Cells::new(spec, b.min, b.max);
        let sec = &solid.sections(&[z])[0];
        build(sec, &cells.diagram(z), &cells).unwrap()
    }

    fn degrees(g: &LayerGraph) -> Vec<usize> {
        let mut d = vec![0; g.nodes.len()];
        for e in &g.edges {
            d[e.a as usize] += 1;
            d[e.b as usize] += 1;
        }
        d
    }

    #[test]
    fn cube_grid_2x2() {
        let g = layer(&Solid::cube(30.0), &CellSpec::Grid { nx: 2, ny: 2 }, 1.0);
        // 4 corners + 4 crossings on the sides + 1 centre
        assert_eq!(g.nodes.len(), 9);
        // 8 outline pieces + 4 inner half-lines
        assert_eq!(g.edges.len(), 12);
        assert_eq!(g.cells.len(), 4);
        for c in &g.cells {
            assert_eq!(c.nodes.len(), 4);
        }
        let pts: Vec<Pt> = g.nodes.iter().map(|n| n.1).collect();
        for p in [
            [15.0, 0.0],
            [30.0, 15.0],
            [15.0, 30.0],
            [0.0, 15.0],
            [15.0, 15.0],
        ] {
            assert!(pts.contains(&p), "{p:?}");
        }
        assert!(degrees(&g).iter().all(|&d| d >= 2));
    }

    #[test]
    fn grid_layers_identical_on_cube() {
        let solid = Solid::cube(30.0);
        let a = layer(&solid, &CellSpec::Grid { nx: 8, ny: 8 }, 0.05);
        let b = layer(&solid, &CellSpec::Grid { nx: 8, ny: 8 }, 17.35);
        assert_eq!(a.nodes, b.nodes);
        assert_eq!(a.edges, b.edges);
        assert_eq!(a.cells, b.cells);
        assert_eq!(a.cells.len(), 64);
        // 9x9 lattice points
        assert_eq!(a.nodes.len(), 81);
    }

    #[test]
    fn holed_block_grid_is_connected_and_even_cells() {
        let g = layer(
            &Solid::holed_block(),
            &CellSpec::Grid { nx: 13, ny: 8 },
            3.0,
        );
        assert!(degrees(&g).iter().all(|&d| d >= 2));
        // The hole's outline is crossed by grid lines (r = 10, cells 5 mm):
        // every cell piece is a closed cycle.
        for c in &g.cells {
            assert!(c.nodes.len() >= 3);
        }
        // total area of the cell cycles = block minus hole polygon
        let area: f64 = g
            .cells
            .iter()
            .map(|c| {
                let pts: Vec<Pt> = c.nodes.iter().map(|&n| g.nodes[n as usize].1).collect();
                crate::geom::ring_area(&pts)
            })
            .sum();
        let sec = &Solid::holed_block().sections(&[3.0])[0];
        let want: f64 = sec.rings.iter().map(|r| r.area()).sum();
        assert!((area - want).abs() < 1e-6, "{area} vs {want}");
    }

    #[test]
    fn random_cells_cover_the_section() {
        for (solid, z) in [
            (Solid::cube(30.0), 12.3),
            (Solid::sphere(20.0), 31.0),
            (Solid::holed_block(), 20.0),
        ] {
            let spec = CellSpec::Random {
                count: 100,
                seed: 7,
            };
            let g = layer(&solid, &spec, z);
            let area: f64 = g
                .cells
                .iter()
                .map(|c| {
                    let pts: Vec<Pt> = c.nodes.iter().map(|&n| g.nodes[n as usize].1).collect();
                    crate::geom::ring_area(&pts)
                })
                .sum();
            let sec = &solid.sections(&[z])[0];
            let want: f64 = sec.rings.iter().map(|r| r.area()).sum();
            assert!(
                (area - want).abs() < 1e-6 * want,
                "{} {area} vs {want}",
                solid.name()
            );
            assert!(degrees(&g).iter().all(|&d| d >= 2));
            // every node key is unique
            let mut keys: Vec<NodeKey> = g.nodes.iter().map(|n| n.0).collect();
            keys.sort();
            keys.dedup();
            assert_eq!(keys.len(), g.nodes.len());
        }
    }

    #[test]
    fn composite_cells_join_at_the_dividing_line() {
        for spec in [
            "composite:grid:4x4,random:30",
            "composite:random:20,grid:3x5",
            "composite:grid:2x2,grid:3x3",
        ] {
            let spec = CellSpec::parse(spec, 5, [30.0, 30.0]).unwrap();
            for (solid, z) in [
                (Solid::cube(30.0), 11.0),
                (Solid::holed_block(), 2.0),
                (Solid::sphere(20.0), 25.0),
            ] {
                let g = layer(&solid, &spec, z);
                let area: f64 = g
                    .cells
                    .iter()
                    .map(|c| {
                        let pts: Vec<Pt> = c.nodes.iter().map(|&n| g.nodes[n as usize].1).collect();
                        crate::geom::ring_area(&pts)
                    })
                    .sum();
                let sec = &solid.sections(&[z])[0];
                let want: f64 = sec.rings.iter().map(|r| r.area()).sum();
                assert!(
                    (area - want).abs() < 1e-6 * want,
                    "{spec:?} {area} vs {want}"
                );
                assert!(degrees(&g).iter().all(|&d| d >= 2), "{spec:?}");
                let mut keys: Vec<NodeKey> = g.nodes.iter().map(|n| n.0).collect();
                keys.sort();
                keys.dedup();
                assert_eq!(keys.len(), g.nodes.len());
                // no two nodes at the same place (T-junctions were merged)
                let mut pts: Vec<(u64, u64)> = g
                    .nodes
                    .iter()
                    .map(|n| (n.1[0].to_bits(), n.1[1].to_bits()))
                    .collect();
                pts.sort();
                pts.dedup();
                assert_eq!(pts.len(), g.nodes.len(), "{spec:?}");
            }
        }
        // grid:2x2 left of grid:3x3 on the cube: left cells 7.5 wide, right 5
        let g = layer(
            &Solid::cube(30.0),
            &CellSpec::parse("composite:grid:2x2,grid:3x3", 0, [30.0, 30.0]).unwrap(),
            1.0,
        );
        assert_eq!(g.cells.len(), 4 + 9);
        assert!(g.nodes.iter().any(|n| n.1 == [15.0, 10.0])); // a T-junction
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
        /// Random cell sets on every built-in solid: the cell cycles tile
        /// the section exactly, no node is dangling, keys are unique, and a
        /// layer planned by the U-turn-free algorithm validates.
        #[test]
        fn random_cells_give_sound_graphs(count in 1usize..80, seed in 0u64..1000, zf in 0.01f64..0.99, which in 0usize..3) {
            let solid = [Solid::cube(30.0), Solid::sphere(20.0), Solid::holed_block()][which].clone();
            let b = solid.bbox();
            let z = b.min[2] + zf * (b.max[2] - b.min[2]);
            let g = layer(&solid, &CellSpec::Random { count, seed }, z);
            let area: f64 = g.cells.iter().map(|c| {
                let pts: Vec<Pt> = c.nodes.iter().map(|&n| g.nodes[n as usize].1).collect();
                crate::geom::ring_area(&pts)
            }).sum();
            let sec = &solid.sections(&[z])[0];
            let want: f64 = sec.rings.iter().map(|r| r.area()).sum();
            proptest::prop_assert!((area - want).abs() < 1e-6 * want.max(1.0), "{} vs {}", area, want);
            proptest::prop_assert!(degrees(&g).iter().all(|&d| d >= 2));
            let mut keys: Vec<NodeKey> = g.nodes.iter().map(|n| n.0).collect();
            keys.sort();
            keys.dedup();
            proptest::prop_assert_eq!(keys.len(), g.nodes.len());
            let geom = crate::plan::LayerGeom {
                z_cut: z,
                z,
                numbers: (0..g.nodes.len() as u32).collect(),
                graph: g,
                skin: Vec::new(),
                skin_full: false,
            };
            let tg = geom.to_graph().unwrap();
            let alg = gcz_traverse::by_name("modified-hierholzer").unwrap();
            let w = alg.plan(&tg, None).unwrap();
            gcz_traverse::validate(&tg, &w).unwrap();
            proptest::prop_assert_eq!(gcz_traverse::metrics(&tg, &w).u_turns, 0);
        }
    }

    #[test]
    fn numbering_keeps_and_reuses() {
        let k = |i: u64| NodeKey::Ring(i);
        let mut n = Numbering::new();
        assert_eq!(n.assign(&[k(10), k(11), k(12)]), vec![0, 1, 2]);
        // 11 vanishes, 13 appears: 1 is not reused on the very next layer
        assert_eq!(n.assign(&[k(12), k(10), k(13)]), vec![2, 0, 3]);
        // now 1 is free again
        assert_eq!(n.assign(&[k(12), k(10), k(14)]), vec![2, 0, 1]);
    }
}
