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

use gcz_traverse::ProposedUpdater;
use gcz_traverse::{
    by_name, converter, generate, metrics, validate, Graph, LayerUpdater, NodeId, Point, Traversal,
    ALGORITHMS,
};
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

type Parts = (Vec<(NodeId, Point)>, Vec<(NodeId, NodeId)>);

fn parts(g: &Graph) -> Parts {
    (g.nodes().collect(), g.edges().collect())
}

/// Mutates a graph slightly: removes and adds some edges, moves some nodes,
/// drops a node, adds a node.
fn mutate(p: &Parts, seed: u64) -> Graph {
    let mut rng = generate::Rng::new(seed);
    let (mut nodes, mut edges) = p.clone();
    for n in nodes.iter_mut() {
        if rng.below(4) == 0 {
            n.1.x += rng.f64() - 0.5;
            n.1.y += rng.f64() - 0.5;
        }
    }
    if !nodes.is_empty() && rng.below(3) == 0 {
        let gone = nodes.remove(rng.below(nodes.len())).0;
        edges.retain(|&(a, b)| a != gone && b != gone);
    }
    let k = rng.below(edges.len() / 4 + 2);
    for _ in 0..k {
        if !edges.is_empty() {
            edges.remove(rng.below(edges.len()));
        }
    }
    let fresh = nodes.iter().map(|n| n.0).max().unwrap_or(0) + 1;
    nodes.push((fresh, Point::new(rng.f64() * 100.0, rng.f64() * 100.0)));
    for _ in 0..k + 1 {
        let a = nodes[rng.below(nodes.len())].0;
        let b = nodes[rng.below(nodes.len())].0;
        if a != b
            && !edges
                .iter()
                .any(|&(x, y)| (x, y) == (a, b) || (x, y) == (b, a))
        {
            edges.push((a, b));
        }
    }
    Graph::new(nodes, edges).unwrap()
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

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// proposed on layer n+1, given layer n's walk, is a valid U-turn-free
    /// (but for forced ones) walk of layer n+1 without travels inside a
    /// component, over several layers of small random changes.
    #[test]
    fn proposed_updates_stay_valid(g in graph_strategy(40), seed in 0u64..1000) {
        let mut up = ProposedUpdater::new();
        let mut prev = g;
        let mut walk = up.plan_first(&prev, None).unwrap();
        for layer in 0..4u64 {
            let next = mutate(&parts(&prev), seed * 10 + layer);
            let start = walk.last().and_then(|id| prev.position(id));
            let (p, _) = up.update_report(&prev, &walk, &next, start).unwrap();
            prop_assert!(validate(&next, &p.walk).is_ok(), "{:?}", validate(&next, &p.walk));
            let m = metrics(&next, &p.walk);
            prop_assert_eq!(m.fast_travels, next.component_count().saturating_sub(1));
            prop_assert_eq!(m.u_turns, p.forced_u_turns);
            prev = next;
            walk = p.walk;
        }
    }

    /// A walk of one graph handed to the updater with an unrelated graph
    /// (ids that clash, edges that do not exist) is still answered validly.
    #[test]
    fn proposed_survives_unrelated_previous_walks(a in graph_strategy(25), b in graph_strategy(25)) {
        let mut up = ProposedUpdater::new();
        let wa = by_name("hierholzer").unwrap().plan(&a, None).unwrap();
        let w = up.update(&a, &wa, &b, None).unwrap();
        prop_assert!(validate(&b, &w).is_ok());
    }

    /// The converter applied on top of any algorithm's walk.
    #[test]
    fn converter_on_top_of_anything(g in graph_strategy(40)) {
        for name in ["hierholzer", "yaman", "naive", "improved-naive"] {
            let w = by_name(name).unwrap().plan(&g, None).unwrap();
            let c = converter::convert(&g, &w);
            prop_assert!(validate(&g, &c).is_ok());
            if ["hierholzer", "yaman"].contains(&name) {
                prop_assert_eq!(metrics(&g, &c).u_turns, gcz_traverse::converter::Converter.plan_report(&g, None).unwrap().forced_u_turns);
            }
        }
    }
}

#[test]
fn grids_planar_and_disconnected_graphs() {
    // square grids n x n, random planar subdivisions, and their disjoint unions
    let mut cases: Vec<Graph> = Vec::new();
    for n in [1, 2, 3, 8, 21] {
        cases.push(generate::grid(n));
    }
    for seed in 0..4 {
        cases.push(generate::random_planar(10, seed));
    }
    // two islands: a grid and a shifted planar graph (ids offset)
    let (mut nodes, mut edges) = parts(&generate::grid(4));
    let (n2, e2) = parts(&generate::random_planar(5, 9));
    nodes.extend(
        n2.iter()
            .map(|&(id, p)| (id + 1000, Point::new(p.x + 20.0, p.y))),
    );
    edges.extend(e2.iter().map(|&(a, b)| (a + 1000, b + 1000)));
    // and a lone triangle
    nodes.extend([
        (5000, Point::new(-10.0, 0.0)),
        (5001, Point::new(-9.0, 0.0)),
        (5002, Point::new(-9.5, 1.0)),
    ]);
    edges.extend([(5000, 5001), (5001, 5002), (5002, 5000)]);
    cases.push(Graph::new(nodes, edges).unwrap());
    // the thesis's worked examples (Figure 3.1's graph has a spur 4-7)
    use gcz_traverse::generate::thesis;
    cases.extend([
        thesis::figure_3_1(),
        thesis::converter_example(),
        thesis::layer0(),
        thesis::layer1(),
        thesis::two_squares(),
        generate::disc_grid(12, 5.3),
        generate::grid_merged(8, 3),
    ]);
    for g in &cases {
        let comps = g.component_count();
        for name in ALGORITHMS {
            let p = by_name(name)
                .unwrap()
                .plan_report(g, Some(Point::new(0.2, 0.1)))
                .unwrap();
            validate(g, &p.walk).unwrap();
            let m = metrics(g, &p.walk);
            if !["naive", "improved-naive"].contains(name) {
                assert_eq!(m.fast_travels, comps - 1, "{name}");
            }
            if ["modified-hierholzer", "converter", "proposed"].contains(name) {
                assert_eq!(m.u_turns, p.forced_u_turns, "{name}");
                if g.leaves().is_empty() {
                    assert_eq!(m.u_turns, 0, "{name}");
                }
            }
        }
    }
}

#[test]
fn leaves_are_reported_not_failed() {
    // a square with a spur 2-4 and a pendant path 0-5-6
    let g = Graph::new(
        [
            (0, Point::new(0.0, 0.0)),
            (1, Point::new(1.0, 0.0)),
            (2, Point::new(1.0, 1.0)),
            (3, Point::new(0.0, 1.0)),
            (4, Point::new(2.0, 2.0)),
            (5, Point::new(-1.0, -1.0)),
            (6, Point::new(-2.0, -1.0)),
        ],
        [(0, 1), (1, 2), (2, 3), (3, 0), (2, 4), (0, 5), (5, 6)],
    )
    .unwrap();
    for name in ["modified-hierholzer", "converter", "proposed"] {
        let p = by_name(name)
            .unwrap()
            .plan_report(&g, Some(Point::new(0.5, 0.5)))
            .unwrap();
        validate(&g, &p.walk).unwrap();
        assert_eq!(p.forced_u_turns, 2);
        assert_eq!(metrics(&g, &p.walk).u_turns, 2, "{name}: {}", p.walk);
    }
    // started at a leaf, that leaf's turn is the walk's end, not a U-turn
    let p = by_name("modified-hierholzer")
        .unwrap()
        .plan_report(&g, Some(Point::new(2.0, 2.0)))
        .unwrap();
    assert_eq!(p.walk.first(), Some(4));
    assert_eq!(metrics(&g, &p.walk).u_turns, 1);
}

/// A sliced sphere with square cells: 200 layers of a disc-clipped grid
/// whose radius follows a sphere; proposed updates layer by layer.
#[test]
fn proposed_through_a_sliced_sphere() {
    let mut up = ProposedUpdater::new();
    let rr: f64 = 10.0;
    let mut prev: Option<(Graph, gcz_traverse::Walk)> = None;
    let mut reused = 0;
    let mut total = 0;
    for k in 1..200 {
        let z = -rr + k as f64 * 0.1;
        let r = (rr * rr - z * z).max(0.0).sqrt();
        if r < 1.5 {
            continue;
        }
        let g = generate::disc_grid(22, r);
        let (w, stats) = match &prev {
            None => (up.plan_first(&g, None).unwrap(), None),
            Some((pg, pw)) => {
                let start = pw.last().and_then(|id| pg.position(id));
                let (p, st) = up.update_report(pg, pw, &g, start).unwrap();
                (p.walk, Some(st))
            }
        };
        validate(&g, &w).unwrap();
        let m = metrics(&g, &w);
        assert_eq!((m.fast_travels, m.u_turns), (0, 0), "layer {k}");
        if let Some(st) = stats {
            reused += st.reused_steps;
            total += 2 * g.edge_count();
        }
        prev = Some((g, w));
    }
    // most of each walk is taken over from the layer below
    assert!(reused * 10 > total * 6, "reused {reused} of {total}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Graph JSON with bytes flipped: parsing fails cleanly or gives a graph
    /// every algorithm handles (what the fuzz target checks at scale).
    #[test]
    fn corrupted_json_never_panics(g in graph_strategy(15), flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6)) {
        let mut bytes = gcz_traverse::json::graph_to_json(&g).into_bytes();
        for (i, b) in flips {
            let n = bytes.len();
            bytes[i % n] = b;
        }
        if let Ok(g2) = gcz_traverse::json::parse_graph(&bytes) {
            for name in ALGORITHMS {
                let w = by_name(name).unwrap().plan(&g2, None).unwrap();
                prop_assert!(validate(&g2, &w).is_ok());
            }
        }
    }
}

/// Layer `layer` of a print-like sequence: the edges of `base` subdivided
/// into chains of two-neighbour nodes (the outline between two wall
/// crossings). Each chain has two versions with their own node ids and
/// lengths; which one a layer shows is drawn per layer and chain (about one
/// chain in `1 / p_change` changes from one layer to the next), so a layer
/// differs from the previous one in whole chains of new nodes, as the
/// bunny's outline does. The ids of the base's nodes never change.
fn chained(base: &Parts, layer: u64, seed: u64, p_change: usize) -> (Graph, Vec<bool>) {
    let (bn, be) = base;
    let pos = |id: NodeId| bn.iter().find(|n| n.0 == id).map(|n| n.1).unwrap();
    let mut nodes = bn.clone();
    let mut edges = Vec::new();
    let mut version = Vec::new();
    for (k, &(a, b)) in be.iter().enumerate() {
        // the version shown at layer L: flips with probability 1/p_change
        let mut v = false;
        for l in 1..=layer {
            let mut r = generate::Rng::new(seed ^ (l * 0x9E37) ^ ((k as u64) << 20));
            if r.below(p_change) == 0 {
                v = !v;
            }
        }
        version.push(v);
        let len = 2 + (k * 7 + usize::from(v) * 3 + seed as usize) % 5;
        let first = 100 + (k as NodeId) * 20 + if v { 10 } else { 0 };
        let (pa, pb) = (pos(a), pos(b));
        let mut prev = a;
        for i in 0..len {
            let t = (i + 1) as f64 / (len + 1) as f64;
            let id = first + i as NodeId;
            // a little bulge, so that chains do not overlap
            let off = if v { 0.3 } else { 0.2 } * (t * (1.0 - t));
            nodes.push((
                id,
                Point::new(
                    pa.x + t * (pb.x - pa.x) + off,
                    pa.y + t * (pb.y - pa.y) - off,
                ),
            ));
            edges.push((prev, id));
            prev = id;
        }
        edges.push((prev, b));
    }
    (Graph::new(nodes, edges).unwrap(), version)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(120))]

    /// proposed over layers whose changes are chains of two-neighbour nodes:
    /// every update is a valid walk of its layer, without U-turns where
    /// modified Hierholzer has none (all but forced ones), with the minimum
    /// of travels, taken over from the issued walk, and reusing every
    /// traversal of an edge both layers have unless it re-planned.
    #[test]
    fn proposed_updates_changing_chains(n in 2usize..7, seed in 0u64..1000, p_change in 2usize..8) {
        let mut up = ProposedUpdater::new();
        let base = parts(&generate::random_planar(n, seed));
        let (mut prev, _) = chained(&base, 0, seed, p_change);
        let mut walk = up.plan_first(&prev, None).unwrap();
        for layer in 1..6u64 {
            let (next, _) = chained(&base, layer, seed, p_change);
            let start = walk.last().and_then(|id| prev.position(id));
            let (p, st) = up.update_report(&prev, &walk, &next, start).unwrap();
            prop_assert!(validate(&next, &p.walk).is_ok(), "{:?}", validate(&next, &p.walk));
            let m = metrics(&next, &p.walk);
            prop_assert_eq!(m.fast_travels, next.component_count().saturating_sub(1));
            let mh = by_name("modified-hierholzer").unwrap().plan(&next, None).unwrap();
            prop_assert!(m.u_turns <= metrics(&next, &mh).u_turns);
            prop_assert_eq!(m.u_turns, p.forced_u_turns);
            let common = next.edges().filter(|&(a, b)| prev.has_edge(a, b)).count();
            if !st.replanned {
                prop_assert!(st.trusted, "{:?}", st);
                prop_assert_eq!(st.reused_steps, 2 * common, "{:?}", st);
            }
            if !st.replanned && st.changed_nodes > 0 {
                // every changed chain has two nodes or more
                prop_assert!(st.two_neighbour >= 2, "{:?}", st);
                // and its nodes, new with new edges, are chain nodes
                prop_assert!(st.chained >= 2, "{:?}", st);
            }
            prev = next;
            walk = p.walk;
        }
    }
}
