//! Tests of the updater's splice, on grids, sliced discs and random
//! planar graphs.

use crate::generate::{disc_grid, grid};
use crate::proposed::ProposedUpdater;
use crate::{by_name, metrics, validate, Graph, LayerUpdater, NodeId, Point, Traversal, Walk};

fn check(next: &Graph, w: &Walk) {
    validate(next, w).unwrap();
    let m = metrics(next, w);
    assert_eq!(m.fast_travels, next.component_count().saturating_sub(1));
    assert_eq!(m.u_turns, 0);
}

/// `g` without the edges for which `drop` holds.
fn without(g: &Graph, drop: impl Fn(Point, Point) -> bool) -> Graph {
    let pos = |id: NodeId| g.position(id).unwrap();
    Graph::new(g.nodes(), g.edges().filter(|&(a, b)| !drop(pos(a), pos(b)))).unwrap()
}

#[test]
fn only_the_boundary_ring_changes() {
    let mut up = ProposedUpdater::new();
    // a sliced sphere's two layers: the square cells inside are the
    // same, the circle and the cells it cuts change
    let (l0, l1) = (disc_grid(22, 8.0), disc_grid(22, 7.7));
    let w0 = up.plan_first(&l0, None).unwrap();
    let (p, st) = up
        .update_report(&l0, &w0, &l1, l0.position(w0.last().unwrap()))
        .unwrap();
    check(&l1, &p.walk);
    assert!(st.trusted && !st.repaired);
    assert!(
        st.changed_nodes > 0 && st.changed_nodes * 4 < l1.node_count(),
        "{st:?} of {}",
        l1.node_count()
    );
    assert!(st.reused_steps * 10 > 2 * l1.edge_count() * 7, "{st:?}");
    // and back again
    let (p2, st2) = up.update_report(&l1, &p.walk, &l0, None).unwrap();
    check(&l0, &p2.walk);
    assert!(st2.trusted);
}

/// A 3 x 3 grid with every outer edge subdivided into `k` nodes, the
/// ones on the side y = 0 numbered from `bottom`.
fn outlined(k: u32, bottom: NodeId) -> Graph {
    let g = grid(3);
    let mut nodes: Vec<(NodeId, Point)> = g.nodes().collect();
    let mut edges = Vec::new();
    let mut other = 500;
    for (a, b) in g.edges() {
        let (pa, pb) = (g.position(a).unwrap(), g.position(b).unwrap());
        let on = |c: f64| c == 0.0 || c == 3.0;
        let outer = (pa.x == pb.x && on(pa.x)) || (pa.y == pb.y && on(pa.y));
        if !outer {
            edges.push((a, b));
            continue;
        }
        let mut p = a;
        for i in 0..k {
            let t = f64::from(i + 1) / f64::from(k + 1);
            let id = if pa.y == 0.0 && pb.y == 0.0 {
                bottom + 10 * (pa.x.min(pb.x) as u32) + i
            } else {
                other += 1;
                other
            };
            nodes.push((
                id,
                Point::new(pa.x + t * (pb.x - pa.x), pa.y + t * (pb.y - pa.y)),
            ));
            edges.push((p, id));
            p = id;
        }
        edges.push((p, b));
    }
    Graph::new(nodes, edges).unwrap()
}

#[test]
fn a_changed_outline_chain_is_spliced_as_one_node() {
    let mut up = ProposedUpdater::new();
    // the bottom side's outline nodes all get new ids: with the corner
    // (two neighbours too) they form one chain of changed nodes from
    // the wall at x = 1 round to the wall at y = 1, and two more
    let (l0, l1) = (outlined(4, 100), outlined(4, 200));
    let w0 = up.plan_first(&l0, None).unwrap();
    let (p, st) = up
        .update_report(&l0, &w0, &l1, l0.position(w0.last().unwrap()))
        .unwrap();
    check(&l1, &p.walk);
    assert!(st.trusted && !st.repaired && !st.replanned, "{st:?}");
    assert!(st.two_neighbour >= 8, "{st:?}");
    // the 3 x 4 new nodes of the bottom side are free: three chains
    // between the corners and the walls at x = 1 and x = 2
    assert_eq!(st.chained, 12, "{st:?}");
    let common = l1.edges().filter(|&(a, b)| l0.has_edge(a, b)).count();
    assert_eq!(st.reused_steps, 2 * common);
    // every new node's two passes go straight through
    for w in p.walk.steps.windows(3) {
        assert_ne!(w[0], w[2]);
    }
}

#[test]
fn the_pairing_merges_its_loops_into_one_walk() {
    let mut up = ProposedUpdater::new();
    // a 10 x 10 grid whose middle 4 x 4 block of nodes is renamed: every
    // node there and its neighbours outside are splice nodes, and the
    // first pairing (neighbour j's copy 0 with neighbour j + 1's copy
    // 1) gives many small loops, which the scan must merge into one
    // closed walk without a U-turn
    let g = grid(10);
    let inner = |p: Point| (2.5..=6.5).contains(&p.x) && (2.5..=6.5).contains(&p.y);
    let f = |id: NodeId| {
        if inner(g.position(id).unwrap()) {
            id + 1000
        } else {
            id
        }
    };
    let next = Graph::new(
        g.nodes().map(|(id, p)| (f(id), p)),
        g.edges().map(|(a, b)| (f(a), f(b))),
    )
    .unwrap();
    let w0 = up.plan_first(&g, None).unwrap();
    let (p, st) = up.update_report(&g, &w0, &next, None).unwrap();
    check(&next, &p.walk);
    assert!(st.trusted && !st.replanned && !st.repaired, "{st:?}");
    assert!(st.merges >= 5, "{st:?}");
    // one closed walk of the one island: no travel
    assert!(!p.walk.steps.contains(&crate::Step::Travel));
    let common = next.edges().filter(|&(a, b)| g.has_edge(a, b)).count();
    assert_eq!(st.reused_steps, 2 * common);
}

#[test]
fn nearest_is_the_graphs() {
    // also with isolated nodes and ties (grid points at equal distance)
    let g = grid(5);
    let mut nodes: Vec<(NodeId, Point)> = g.nodes().collect();
    nodes.push((900, Point::new(2.5, 2.5)));
    nodes.push((901, Point::new(0.0, 0.0)));
    let nodes: Vec<_> = nodes.into_iter().filter(|&(id, _)| id != 0).collect();
    let g = Graph::new(nodes, g.edges().filter(|&(a, b)| a != 0 && b != 0)).unwrap();
    let mut rng = crate::generate::SplitMix64(3);
    for i in 0..200 {
        let p = if i < 50 {
            Point::new(f64::from(i % 7) * 0.5, f64::from(i / 7) * 0.5)
        } else {
            Point::new(rng.next_f64() * 7.0 - 1.0, rng.next_f64() * 7.0 - 1.0)
        };
        let odd = |v: u32| v % 2 == 1;
        assert_eq!(super::assemble::nearest(&g, p, &|_| true), g.nearest_any(p));
        assert_eq!(super::assemble::nearest(&g, p, &odd), g.nearest(p, odd));
    }
}

#[test]
fn merge_diff_is_the_set_difference() {
    use proptest::prelude::*;
    let mut runner = proptest::test_runner::TestRunner::default();
    // (small keys, and keys next to KEY_END = u64::MAX)
    let key = prop_oneof![0u64..200, u64::MAX - 100..u64::MAX];
    let keys = proptest::collection::btree_set(key, 0..60);
    runner
        .run(&(keys.clone(), keys), |(a, b)| {
            use crate::graph::EdgeKeys;
            let (pk, nk) = (
                EdgeKeys::new(a.iter().copied()),
                EdgeKeys::new(b.iter().copied()),
            );
            let (mut gone, mut new) = (vec![7; a.len() + 2], vec![7; b.len() + 2]);
            let (ng, nn) = super::diff::merge_diff(&pk, &nk, &mut gone, &mut new);
            let want_gone: Vec<u64> = a.difference(&b).copied().collect();
            let want_new: Vec<u64> = b.difference(&a).copied().collect();
            prop_assert_eq!(&gone[..ng], &want_gone[..]);
            prop_assert_eq!(&new[..nn], &want_new[..]);
            Ok(())
        })
        .unwrap();
}

#[test]
#[should_panic(expected = "strictly increasing")]
fn edge_keys_must_increase() {
    crate::graph::EdgeKeys::new([1, 3, 3]);
}

#[test]
#[should_panic(expected = "strictly increasing")]
fn edge_keys_must_be_below_the_end() {
    crate::graph::EdgeKeys::new([1, u64::MAX]);
}

#[test]
fn everything_changes() {
    let mut up = ProposedUpdater::new();
    // the same drawing under other ids: no node is kept
    let g = grid(5);
    let w0 = up.plan_first(&g, None).unwrap();
    let other = Graph::new(
        g.nodes().map(|(id, p)| (id + 1000, p)),
        g.edges().map(|(a, b)| (a + 1000, b + 1000)),
    )
    .unwrap();
    let (p, st) = up.update_report(&g, &w0, &other, None).unwrap();
    check(&other, &p.walk);
    assert!(2 * st.changed_nodes > other.node_count());
    assert_eq!(st.reused_steps, 0);
    // planned afresh: the walk modified Hierholzer gives
    assert!(st.replanned);
    assert_eq!(
        p.walk,
        crate::modified_hierholzer::ModifiedHierholzer
            .plan(&other, None)
            .unwrap()
    );
    // with half the layer changed it is still spliced (12 renamed
    // nodes and their 6 neighbours of 36)
    let half = Graph::new(
        g.nodes()
            .map(|(id, p)| (if p.x < 1.5 { id + 1000 } else { id }, p)),
        g.edges().map(|(a, b)| {
            let f = |id: NodeId| {
                if g.position(id).unwrap().x < 1.5 {
                    id + 1000
                } else {
                    id
                }
            };
            (f(a), f(b))
        }),
    )
    .unwrap();
    let (p, st) = up.update_report(&g, &w0, &half, None).unwrap();
    check(&half, &p.walk);
    assert!(!st.replanned && st.reused_steps > 0, "{st:?}");
}

#[test]
fn an_island_splits_and_merges() {
    let mut up = ProposedUpdater::new();
    // a 6 x 6 grid cut in two along x = 3 (the edges across x = 2.5..3.5
    // of the row lines removed), and joined again
    let whole = grid(6);
    let cut = without(&whole, |a, b| a.y == b.y && a.x.min(b.x) == 2.0);
    assert_eq!(cut.component_count(), 2);
    let w0 = up.plan_first(&whole, None).unwrap();
    let (p1, st1) = up.update_report(&whole, &w0, &cut, None).unwrap();
    check(&cut, &p1.walk);
    assert!(st1.trusted && st1.reused_steps > 0);
    assert_eq!(metrics(&cut, &p1.walk).fast_travels, 1);
    let (p2, st2) = up
        .update_report(&cut, &p1.walk, &whole, Some(Point::new(6.0, 6.0)))
        .unwrap();
    check(&whole, &p2.walk);
    assert!(st2.trusted);
    assert_eq!(p2.walk.first(), Some(crate::generate::grid_id(6, 6, 6)));
}

#[test]
fn an_island_appears_and_vanishes() {
    let mut up = ProposedUpdater::new();
    let a = grid(4);
    let (mut nodes, mut edges): (Vec<_>, Vec<_>) = (a.nodes().collect(), a.edges().collect());
    nodes.extend([
        (100, Point::new(10.0, 0.0)),
        (101, Point::new(11.0, 0.0)),
        (102, Point::new(10.5, 1.0)),
    ]);
    edges.extend([(100, 101), (101, 102), (102, 100)]);
    let b = Graph::new(nodes, edges).unwrap();
    let wa = up.plan_first(&a, None).unwrap();
    let (pb, stb) = up.update_report(&a, &wa, &b, None).unwrap();
    check(&b, &pb.walk);
    assert_eq!(stb.changed_nodes, 3);
    // a cycle of free nodes: the new island is walked twice round
    assert_eq!(stb.chained, 3);
    let tri = |s: &crate::Step| matches!(s, crate::Step::Node(id) if *id >= 100);
    assert_eq!(pb.walk.steps.iter().filter(|s| tri(s)).count(), 7);
    assert_eq!(stb.reused_steps, 2 * a.edge_count());
    let (pa, sta) = up.update_report(&b, &pb.walk, &a, None).unwrap();
    check(&a, &pa.walk);
    assert!(sta.trusted);
    assert_eq!(sta.reused_steps, 2 * a.edge_count());
}

/// The islands found from the circuits are the graph's components: on
/// random graphs of several islands, with the walk's closed segments
/// (some kept from a previous walk, some as steps) and with one island
/// in two circuits.
#[test]
fn islands_of_circuits_are_the_components() {
    use super::assemble::{islands_of, Circuit};
    use crate::Step;
    let same_partition = |g: &Graph, got: &[u32], want: &[u32]| {
        for v in 0..g.node_count() {
            for w in 0..g.node_count() {
                assert_eq!(got[v] == got[w], want[v] == want[w], "nodes {v} {w}");
            }
            assert_eq!(got[v] == super::NIL, want[v] == super::NIL);
        }
    };
    let mut several = 0;
    for seed in 0..40u32 {
        // two to four random planar islands side by side
        let (mut nodes, mut edges) = (Vec::new(), Vec::new());
        for k in 0..2 + seed % 3 {
            let part =
                crate::generate::random_planar(3 + (seed + k) as usize % 5, (seed * 7 + k) as u64);
            let shift = 1000 * k;
            nodes.extend(
                part.nodes()
                    .map(|(id, p)| (id + shift, Point::new(p.x + 100.0 * k as f64, p.y))),
            );
            edges.extend(part.edges().map(|(a, b)| (a + shift, b + shift)));
        }
        let g = Graph::new(nodes, edges).unwrap();
        let w = by_name("modified-hierholzer")
            .unwrap()
            .plan(&g, None)
            .unwrap();
        let segs: Vec<&[Step]> = w.steps.split(|s| *s == Step::Travel).collect();
        // every other segment as positions of the walk, the rest as steps
        let mut circuits = Vec::new();
        let mut lo = 0u32;
        for (k, seg) in segs.iter().enumerate() {
            let hi = lo + seg.len() as u32;
            circuits.push(if k % 2 == 0 {
                Circuit::Kept(lo, hi)
            } else {
                Circuit::Ids(seg.to_vec(), 0)
            });
            lo = hi + 1;
        }
        // one island's walk in two pieces sharing its first node
        if let Some(first) = segs.first().filter(|s| s.len() >= 5) {
            let cut = (1..first.len() - 1).find(|&i| first[i] == first[0]);
            if let Some(i) = cut {
                circuits[0] = Circuit::Ids(first[..=i].to_vec(), 0);
                circuits.push(Circuit::Ids(first[i..].to_vec(), 0));
            }
        }
        let (got, n) = islands_of(&g, &w.steps, &circuits);
        let (want, m) = g.components();
        assert_eq!(n, m, "seed {seed}");
        same_partition(&g, &got, want);
        several += usize::from(m > 1);
    }
    assert!(several > 30);
}

#[test]
fn other_walks_are_checked() {
    let mut up = ProposedUpdater::new();
    let (l0, l1) = (disc_grid(12, 5.0), disc_grid(12, 4.8));
    // Hierholzer's walk has U-turns; the updater did not issue it
    let h = by_name("hierholzer").unwrap().plan(&l0, None).unwrap();
    assert!(metrics(&l0, &h).u_turns > 0);
    let (p, st) = up.update_report(&l0, &h, &l1, None).unwrap();
    check(&l1, &p.walk);
    assert!(!st.trusted);
    // an issued walk changed afterwards is not trusted either
    let mut w = up.plan_first(&l0, None).unwrap();
    let n = w.steps.len();
    w.steps[..n - 1].reverse(); // the walk backwards, started one step on
    w.steps[n - 1] = w.steps[0];
    validate(&l0, &w).unwrap();
    let (p, st) = up.update_report(&l0, &w, &l1, None).unwrap();
    check(&l1, &p.walk);
    assert!(!st.trusted);
    // a double tracing of one island in two closed pieces joined by a
    // needless travel is re-joined
    let sq = grid(1);
    let two = Walk::from_segments([vec![0, 1, 3, 2, 0], vec![0, 2, 3, 1, 0]]);
    validate(&sq, &two).unwrap();
    let w = up.update(&sq, &two, &sq, None).unwrap();
    check(&sq, &w);
    assert_eq!(metrics(&sq, &w).fast_travels, 0);
}
