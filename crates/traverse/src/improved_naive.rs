//! The improved naive algorithm (thesis 4.1.2, Algorithm 10): traverse a
//! cell all the way round from the current node; then continue with a cell
//! not yet traversed at the node where it ended, or, if there is none,
//! travel to the nearest node that still has one.
//!
//! Cells are the faces of the drawing, boundary included
//! ([`crate::faces`]). Among several untraversed cells at a node the first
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

use crate::components::{forced_u_turns, plan_by_component};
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
                        let p = g.pos[cur as usize];
                        let mut best: Option<(f64, u32)> = None;
                        for &v in nodes {
                            if open[v as usize] == 0 {
                                continue;
                            }
                            let q = g.pos[v as usize];
                            let d = (q.x - p.x).powi(2) + (q.y - p.y).powi(2);
                            if !matches!(best, Some((bd, _)) if d >= bd) {
                                best = Some((d, v));
                            }
                        }
                        let Some((_, v)) = best else { break };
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
                    open[fs.dart_src[k as usize] as usize] -= 1;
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
        let forced = forced_u_turns(g, &walk);
        Ok(Planned {
            walk,
            u_turns_before_fallback: 0,
            forced_u_turns: forced,
        })
    }
}
