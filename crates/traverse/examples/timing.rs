//! Per-algorithm timing in CPU time of this thread
//! (CLOCK_THREAD_CPUTIME_ID), best of 7 batches:
//! `cargo run --release -p gcz-traverse --example timing [iterations]`.
use gcz_traverse::ProposedUpdater;
use gcz_traverse::{by_name, generate, metrics, Graph, LayerUpdater, ALGORITHMS};

use gcz_traverse::thread_cpu_seconds as now;

/// Best per-call time (s) of `f` on fresh clones of `g` (clone cost removed).
fn best(n: usize, g: &Graph, mut f: impl FnMut(&Graph)) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let clones: Vec<Graph> = (0..n).map(|_| g.clone()).collect();
        let t = now();
        for c in &clones {
            f(c);
        }
        best = best.min((now() - t) / n as f64);
    }
    best
}

/// A sphere of radius 10 sliced every 0.1 with square cells of 1 (a
/// 22 x 22 grid): total time over all layers of proposed (updating) and of
/// modified Hierholzer (from scratch), best of 5 runs.
fn sphere() {
    let mut up = ProposedUpdater::new();
    let rr: f64 = 10.0;
    let graphs: Vec<Graph> = (1..200)
        .filter_map(|k| {
            let z = -rr + k as f64 * 0.1;
            let r = (rr * rr - z * z).max(0.0).sqrt();
            (r >= 1.5).then(|| generate::disc_grid(22, r))
        })
        .collect();
    let mh = by_name("modified-hierholzer").unwrap();
    // the walks, as a run produces them
    let mut walks = vec![up.plan_first(&graphs[0], None).unwrap()];
    for k in 1..graphs.len() {
        let s = graphs[k - 1].position(walks[k - 1].last().unwrap());
        let w = up
            .update(&graphs[k - 1], &walks[k - 1], &graphs[k], s)
            .unwrap();
        walks.push(w);
    }
    let (mut tp, mut tm) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..5 {
        let fresh: Vec<Graph> = graphs.to_vec();
        let t = now();
        for k in 1..graphs.len() {
            let s = graphs[k - 1].position(walks[k - 1].last().unwrap());
            std::hint::black_box(
                up.update(&graphs[k - 1], &walks[k - 1], &fresh[k], s)
                    .unwrap(),
            );
        }
        tp = tp.min(now() - t);
        let fresh: Vec<Graph> = graphs.to_vec();
        let t = now();
        for k in 1..graphs.len() {
            let s = graphs[k - 1].position(walks[k - 1].last().unwrap());
            std::hint::black_box(mh.plan(&fresh[k], s).unwrap());
        }
        tm = tm.min(now() - t);
    }
    let edges: usize = graphs.iter().map(|g| g.edge_count()).sum();
    println!(
        "sphere r=10, 22x22 grid cells, {} layers ({} edges): proposed {:.2} ms, modified-hierholzer {:.2} ms, ratio {:.2}",
        graphs.len() - 1,
        edges,
        tp * 1e3,
        tm * 1e3,
        tp / tm
    );
}

fn main() {
    let mut up = ProposedUpdater::new();
    sphere();
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let grid = generate::grid(21);
    let planar = generate::random_planar(23, 7);
    for (gname, g) in [("grid21", &grid), ("planar400", &planar)] {
        println!(
            "{gname}: {} nodes, {} edges",
            g.node_count(),
            g.edge_count()
        );
        for name in ALGORITHMS {
            let alg = by_name(name).unwrap();
            let dt = best(n, g, |c| {
                std::hint::black_box(alg.plan(c, None).unwrap());
            });
            let p = alg.plan_report(g, None).unwrap();
            let m = metrics(g, &p.walk);
            println!(
                "  plan {name:20} {:8.1} us  travels {:4} u-turns {:4} (before fallback {})",
                dt * 1e6,
                m.fast_travels,
                m.u_turns,
                p.u_turns_before_fallback
            );
        }
        let w = up.plan_first(g, None).unwrap();
        let s = g.position(w.last().unwrap());
        let _ = up.update(g, &w, g, s);
        let nexts = [
            ("same", g.clone()),
            ("corner-merged", generate::grid_merged(21, 3)),
            ("other-cells", generate::random_planar(23, 8)),
        ];
        let mh = by_name("modified-hierholzer").unwrap();
        for (nname, next) in &nexts {
            let tu = best(n, next, |c| {
                std::hint::black_box(up.update(g, &w, c, s).unwrap());
            });
            let mt = best(n, next, |c| {
                std::hint::black_box(mh.plan(c, s).unwrap());
            });
            let (p, st) = up.update_report(g, &w, next, s).unwrap();
            let m = metrics(next, &p.walk);
            println!(
                "  update -> {nname:14} proposed {:7.1} us  modified-hierholzer {:7.1} us  ratio {:.2}  (u-turns {}, travels {}, reused {} of {} steps, {} of {} nodes changed, repaired {})",
                tu * 1e6, mt * 1e6, tu / mt, m.u_turns, m.fast_travels, st.reused_steps, 2 * next.edge_count(), st.changed_nodes, next.node_count(), st.repaired
            );
        }
    }
}
