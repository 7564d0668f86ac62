//! Property tests of the gcz-traverse algorithms on random graphs.
//!
//! Guarantee tested for the U-turn-free algorithms (modified-hierholzer,
//! converter, proposed): on every graph, the walk's U-turns are exactly the
//! forced ones, one per degree-1 node that is not where a closed walk
//! starts. In particular a connected graph of minimum degree >= 2 gets zero
//! U-turns, 2-edge-connected or not (see crates/traverse/src/transitions.rs
//! for the proof; the exceptions Thomassen 1990 describes concern
//! *bidirectional* double tracings, where each edge must be traversed once
//! in each direction, which these algorithms do not require).

use gcz_traverse::{by_name, metrics, validate, Graph, NodeId, Point, ALGORITHMS};
use proptest::prelude::*;

/// A random graph: n nodes at random positions, random edges (as index
/// pairs, deduplicated, no self-loops), possibly disconnected.
fn graph_strategy(max_n: usize) -> impl Strategy<Value = Graph> {
    (2..max_n)
        .prop_flat_map(|n| {
            (
                proptest::collection::vec((0.0f64..100.0, 0.0f64..100.0), n),
                proptest::collection::vec((0..n, 0..n), 1..3 * n),
            )
        })
        .prop_map(|(pts, raw)| {
            let mut set = std::collections::BTreeSet::new();
            for (a, b) in raw {
                if a != b {
                    set.insert((a.min(b) as NodeId, a.max(b) as NodeId));
                }
            }
            Graph::new(
                pts.iter()
                    .enumerate()
                    .map(|(i, &(x, y))| (i as NodeId * 3 + 1, Point::new(x, y))),
                set.into_iter().map(|(a, b)| (a * 3 + 1, b * 3 + 1)),
            )
            .unwrap()
        })
}

fn implemented() -> Vec<&'static str> {
    ALGORITHMS
        .iter()
        .copied()
        .filter(|n| by_name(n).is_some())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn every_algorithm_double_traces(g in graph_strategy(40), sx in 0.0f64..100.0, sy in 0.0f64..100.0) {
        let comps = g.component_count();
        for name in implemented() {
            let alg = by_name(name).unwrap();
            let p = alg.plan_report(&g, Some(Point::new(sx, sy))).unwrap();
            prop_assert!(validate(&g, &p.walk).is_ok(), "{name}: {:?} on {:?}", validate(&g, &p.walk), p.walk);
            let m = metrics(&g, &p.walk);
            prop_assert_eq!(m.edges_doubled, g.edge_count());
            if ["hierholzer", "modified-hierholzer", "yaman", "converter", "proposed"].contains(&name) {
                prop_assert_eq!(m.fast_travels, comps.saturating_sub(1), "{}", name);
            }
            if ["modified-hierholzer", "converter", "proposed"].contains(&name) {
                prop_assert_eq!(m.u_turns, p.forced_u_turns, "{}: {}", name, p.walk);
                if g.leaves().is_empty() {
                    prop_assert_eq!(m.u_turns, 0);
                }
            }
        }
    }

    #[test]
    fn walks_start_at_the_nearest_node(g in graph_strategy(30), sx in 0.0f64..100.0, sy in 0.0f64..100.0) {
        let s = Point::new(sx, sy);
        let nearest = g
            .nodes()
            .filter(|&(id, _)| g.degree(id).unwrap() > 0)
            .map(|(id, p)| (p.dist(s), id))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for name in ["hierholzer", "modified-hierholzer", "converter", "proposed", "yaman", "improved-naive"] {
            let Some(alg) = by_name(name) else { continue };
            let w = alg.plan(&g, Some(s)).unwrap();
            let first = w.first();
            let want = nearest.map(|x| x.1);
            // ties in distance may pick another node at the same distance
            if first != want {
                let d1 = g.position(first.unwrap()).unwrap().dist(s);
                prop_assert!((d1 - nearest.unwrap().0).abs() < 1e-12, "{name}: starts at {first:?}, nearest {want:?}");
            }
        }
    }
}
