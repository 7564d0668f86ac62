//! The improved naive algorithm (thesis 4.1.2, Algorithm 10): traverse a
//! cell all the way round from the current node; then continue with a cell
//! not yet traversed at the node where it ended, or, if there is none,
//! travel to the nearest node that still has one.
//!
//! Cells are the faces of the drawing, boundary included
//! (the `faces` module (src/faces.rs)). Among several untraversed cells at a node the first
//! counter-clockwise (from the +x axis) is taken. The nearest-node search
//! stays inside the component; components are visited nearest-first.
//!
//! ```
//! use gcz_traverse::{generate, improved_naive::ImprovedNaive, metrics, naive::Naive, validate, Traversal};
//! let g = generate::grid(5);
//! let w = ImprovedNaive.plan(&g, None).unwrap();
//! validate(&g, &w).unwrap();
//! let naive = Naive.plan(&g, None).unwrap();
//! assert!(metrics(&g, &w).fast_travels < metrics(&g, &naive).fast_travels);
//! ```

use crate::components::plan_by_component;
use crate::faces::{faces, next_dart};
use crate::graph::Graph;
use crate::{Error, Planned, Point, Traversal};

/// Algorithm 10. Stateless.
#[derive(Clone, Copy, Debug, Default)]
pub struct ImprovedNaive;

impl Traversal for ImprovedNaive {
    fn name(&self) -> &'static str {
        "improved-naive"
    }
    fn plan_report(&self, g: &Graph, start: Option<Point>) -> Result<Planned, Error> {
        let fs = faces(g);
        let (comp, ncomp) = g.components();
        let mut comp_nodes: Vec<Vec<u32>> = vec![Vec::new(); ncomp];
        for v in 0..g.node_count() as u32 {
            if g.deg(v) > 0 {
                comp_nodes[comp[v as usize] as usize].push(v);
            }
        }
        let mut done = vec![false; fs.len()];
        // untraversed-cell darts per node
        let mut open: Vec<u32> = (0..g.node_count() as u32)
            .map(|v| g.deg(v) as u32)
            .collect();
        let walk = plan_by_component(g, start, |s| {
            let nodes = &comp_nodes[comp[s as usize] as usize];
            let mut open_nodes = nodes.len();
            let mut index = Buckets::new(g, nodes);
            let mut segs: Vec<Vec<u32>> = Vec::new();
            let mut seg = vec![s];
            let mut cur = s;
            loop {
                let range = g.adj_start[cur as usize]..g.adj_start[cur as usize + 1];
                let found = range
                    .clone()
                    .find(|&k| !done[fs.dart_face[k as usize] as usize]);
                let d0 = match found {
                    Some(k) => k,
                    None => {
                        // nearest node with an untraversed cell
                        if open_nodes == 0 {
                            break;
                        }
                        let Some(v) = index.nearest(g.pos[cur as usize], &open) else {
                            break;
                        };
                        if seg.len() >= 2 {
                            segs.push(std::mem::replace(&mut seg, vec![v]));
                        } else {
                            seg = vec![v];
                        }
                        cur = v;
                        continue;
                    }
                };
                let f = fs.dart_face[d0 as usize];
                done[f as usize] = true;
                for &k in fs.darts(f) {
                    let o = &mut open[fs.dart_src[k as usize] as usize];
                    *o -= 1;
                    if *o == 0 {
                        open_nodes -= 1;
                    }
                }
                let mut k = d0;
                loop {
                    seg.push(g.adj[k as usize].0);
                    k = next_dart(g, k);
                    if k == d0 {
                        break;
                    }
                }
            }
            if seg.len() >= 2 {
                segs.push(seg);
            }
            Ok(segs)
        })?;
        Ok(Planned::without_fallback(g, walk))
    }
}

/// A uniform bucket grid over a component's nodes for nearest-node queries
/// among the nodes that still have an untraversed cell (`open > 0`); nodes
/// found closed are dropped from their bucket as the search meets them.
struct Buckets {
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    /// per bucket: its nodes (live ones first) and the live count
    items: Vec<Vec<(u32, f64, f64)>>,
}

impl Buckets {
    fn new(g: &Graph, nodes: &[u32]) -> Buckets {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for &v in nodes {
            let p = g.pos[v as usize];
            x0 = x0.min(p.x);
            y0 = y0.min(p.y);
            x1 = x1.max(p.x);
            y1 = y1.max(p.y);
        }
        let n = nodes.len().max(1);
        let side = ((x1 - x0).max(y1 - y0)).max(1e-12);
        let per = (n as f64).sqrt().ceil().clamp(1.0, 1024.0) as usize;
        let cell = side / per as f64;
        let nx = (((x1 - x0) / cell) as usize + 1).min(1024);
        let ny = (((y1 - y0) / cell) as usize + 1).min(1024);
        let mut items = vec![Vec::new(); nx * ny];
        let mut b = Buckets {
            x0,
            y0,
            cell,
            nx,
            ny,
            items: Vec::new(),
        };
        for &v in nodes {
            let p = g.pos[v as usize];
            let (i, j) = b.at(p.x, p.y);
            items[j * nx + i].push((v, p.x, p.y));
        }
        b.items = items;
        b
    }
    fn at(&self, x: f64, y: f64) -> (usize, usize) {
        let i = ((x - self.x0) / self.cell).floor();
        let j = ((y - self.y0) / self.cell).floor();
        let c = |t: f64, n: usize| {
            if t.is_nan() || t < 0.0 {
                0
            } else {
                (t as usize).min(n - 1)
            }
        };
        (c(i, self.nx), c(j, self.ny))
    }
    /// Nearest live node to `p` (ties: lowest index).
    fn nearest(&mut self, p: Point, open: &[u32]) -> Option<u32> {
        let (ci, cj) = self.at(p.x, p.y);
        let mut best: Option<(f64, u32)> = None;
        let rmax = self.nx.max(self.ny);
        for r in 0..=rmax {
            // the cells at Chebyshev distance exactly r
            let (ci, cj, r) = (ci as isize, cj as isize, r as isize);
            for dj in -r..=r {
                let j = cj + dj;
                if j < 0 || j >= self.ny as isize {
                    continue;
                }
                let step = if dj.abs() == r { 1 } else { (2 * r).max(1) };
                let mut di = -r;
                while di <= r {
                    let i = ci + di;
                    di += step;
                    if i < 0 || i >= self.nx as isize {
                        continue;
                    }
                    let bucket = &mut self.items[j as usize * self.nx + i as usize];
                    let mut k = 0;
                    while k < bucket.len() {
                        let (v, x, y) = bucket[k];
                        if open[v as usize] == 0 {
                            bucket.swap_remove(k);
                            continue;
                        }
                        let d = (x - p.x).powi(2) + (y - p.y).powi(2);
                        if !matches!(best, Some((bd, bv)) if (d, v) >= (bd, bv)) {
                            best = Some((d, v));
                        }
                        k += 1;
                    }
                }
            }
            let r = r as usize;
            if let Some((bd, _)) = best {
                // every bucket beyond ring r is at least r cells away
                let reach = r as f64 * self.cell;
                if bd < reach * reach {
                    break;
                }
            }
        }
        best.map(|(_, v)| v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{random_connected, Rng};

    #[test]
    fn bucket_search_matches_brute_force() {
        let g = random_connected(300, 100, 5);
        let nodes: Vec<u32> = (0..300).collect();
        let mut rng = Rng::new(1);
        let mut open: Vec<u32> = (0..300).map(|_| rng.below(3) as u32).collect();
        let mut b = Buckets::new(&g, &nodes);
        for _ in 0..200 {
            let p = Point::new(rng.f64() * 1.2 - 0.1, rng.f64() * 1.2 - 0.1);
            let brute = nodes
                .iter()
                .copied()
                .filter(|&v| open[v as usize] > 0)
                .min_by(|&a, &c| {
                    let da = g.pos[a as usize].dist(p);
                    let dc = g.pos[c as usize].dist(p);
                    da.total_cmp(&dc).then(a.cmp(&c))
                });
            assert_eq!(b.nearest(p, &open), brute);
            // close a few nodes as the traversal does
            let k = rng.below(300);
            open[k] = 0;
        }
    }

    /// By hand: A from 0 (0-1-4-3-0), then the boundary, also at 0; then
    /// no cell is left at 0 and the nearest node with one is 1 (distance 1;
    /// 4 is at 1.41): travel, then B from 1.
    #[test]
    fn two_squares_by_hand() {
        let g = crate::test_graphs::two_squares();
        let w = ImprovedNaive.plan(&g, Some(Point::new(0.0, 0.0))).unwrap();
        let want = crate::Walk::from_segments([
            vec![0, 1, 4, 3, 0, 3, 4, 5, 2, 1, 0],
            vec![1, 2, 5, 4, 1],
        ]);
        assert_eq!(w, want);
    }

    #[test]
    fn fewer_travels_than_naive_on_a_grid() {
        let g = crate::generate::grid(6);
        let a = crate::metrics(&g, &ImprovedNaive.plan(&g, None).unwrap()).fast_travels;
        let b = crate::metrics(&g, &crate::naive::Naive.plan(&g, None).unwrap()).fast_travels;
        assert!(a < b, "{a} vs {b}");
    }
}
