//! Traversal time of modified Hierholzer and proposed on one of the thesis's
//! 16 cases, as `gcz plan --bench` measures it (thread CPU time of
//! `plan_layers`, best of N runs), without the G-code and the other
//! algorithms:
//! `cargo run --release -p gcz-planner --example case -- [CASE...] [--runs N]`
//! where CASE is a substring of the case names ("sphere grid", "bunny", ...;
//! default all). The bunny is read from ../shared/corpus relative to the
//! workspace root.
use gcz_planner::plan::{build_geometry, plan_layers};
use gcz_planner::report::thesis_cases;
use gcz_planner::{Mesh, Solid};
use gcz_traverse::ProposedUpdater;
use gcz_traverse::{LayerUpdater, Traversal};

fn main() {
    let mut up = ProposedUpdater::new();
    let mut runs = 5usize;
    let mut stats = false;
    let mut cg = false;
    let mut prof = 0usize;
    let mut pair = 0usize;
    let mut filters: Vec<String> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--pair" {
            pair = args
                .next()
                .and_then(|s| s.parse().ok())
                .unwrap_or(usize::MAX);
        } else if a == "--prof" {
            prof = args.next().and_then(|s| s.parse().ok()).unwrap_or(100);
        } else if a == "--stats" {
            stats = true;
        } else if a == "--cg" {
            cg = true;
        } else if a == "--runs" {
            runs = args.next().and_then(|s| s.parse().ok()).unwrap_or(5);
        } else {
            filters.push(a);
        }
    }
    let stl = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/corpus/stl/stanford_bunny_JerryAZR.stl"
    );
    let bunny = std::fs::read(stl)
        .ok()
        .and_then(|b| Mesh::from_stl_bytes(&b).ok())
        .map(|mut m| {
            m.to_origin();
            Solid::Mesh(m)
        });
    for (name, solid, cells) in thesis_cases(bunny.as_ref(), 7) {
        if !filters.is_empty() && !filters.iter().any(|f| name.contains(f.as_str())) {
            continue;
        }
        let geoms = build_geometry(&solid, &cells, 0.1).expect("geometry");
        if prof > 0 {
            // for a profiler: only the updates, over and over
            let graphs: Vec<_> = geoms.iter().map(|g| g.to_graph().expect("graph")).collect();
            let mut walks = vec![up.plan_first(&graphs[0], None).expect("plan")];
            for k in 1..graphs.len() {
                let s = graphs[k - 1].position(walks[k - 1].last().expect("walk"));
                walks.push(
                    up.update(&graphs[k - 1], &walks[k - 1], &graphs[k], s)
                        .expect("update"),
                );
            }
            // the updater trusts only the walk it returned last (it then
            // skips checking its steps), as in a print's layer loop; so
            // before each timed update of layers k-1 -> k, a walk of layer
            // k-1 is made again, untimed (planned for the first layer,
            // updated from layer k-2 for the others)
            let reissue = |up: &mut ProposedUpdater, k: usize| {
                if k == 1 {
                    up.plan_first(&graphs[0], None).expect("plan")
                } else {
                    let s = graphs[k - 2].position(walks[k - 2].last().expect("walk"));
                    up.update(&graphs[k - 2], &walks[k - 2], &graphs[k - 1], s)
                        .expect("update")
                }
            };
            if pair == usize::MAX {
                // every pair of layers, each `prof` times in a row (warm)
                let (mut tp, mut tm) = (0.0, 0.0);
                for k in 1..graphs.len() {
                    for _ in 0..prof {
                        let w = reissue(&mut up, k);
                        let s = graphs[k - 1].position(w.last().expect("walk"));
                        let t = gcz_traverse::thread_cpu_seconds();
                        std::hint::black_box(
                            up.update(&graphs[k - 1], &w, &graphs[k], s)
                                .expect("update"),
                        );
                        tp += gcz_traverse::thread_cpu_seconds() - t;
                    }
                    let s = graphs[k - 1].position(walks[k - 1].last().expect("walk"));
                    let t = gcz_traverse::thread_cpu_seconds();
                    for _ in 0..prof {
                        std::hint::black_box(
                            gcz_traverse::modified_hierholzer::ModifiedHierholzer
                                .plan(&graphs[k], s)
                                .expect("plan"),
                        );
                    }
                    tm += gcz_traverse::thread_cpu_seconds() - t;
                }
                println!(
                    "{name}: all layers warm: updates {:.2} ms, MH {:.2} ms per run, ratio {:.2}",
                    tp * 1e3 / prof as f64,
                    tm * 1e3 / prof as f64,
                    tp / tm
                );
                continue;
            }
            if pair > 0 && pair < graphs.len() {
                // one pair of layers over and over (warm caches)
                let k = pair;
                let s = graphs[k - 1].position(walks[k - 1].last().expect("walk"));
                let mut tp = 0.0;
                for _ in 0..prof {
                    let w = reissue(&mut up, k);
                    let t = gcz_traverse::thread_cpu_seconds();
                    std::hint::black_box(
                        up.update(&graphs[k - 1], &w, &graphs[k], s)
                            .expect("update"),
                    );
                    tp += gcz_traverse::thread_cpu_seconds() - t;
                }
                let t = gcz_traverse::thread_cpu_seconds();
                for _ in 0..prof {
                    std::hint::black_box(
                        gcz_traverse::modified_hierholzer::ModifiedHierholzer
                            .plan(&graphs[k], s)
                            .expect("plan"),
                    );
                }
                let tm = gcz_traverse::thread_cpu_seconds() - t;
                println!(
                    "{name}: layer {k} ({} nodes): update {:.2} us, MH {:.2} us (MH on a fresh copy of the graph each time would also compute its components)",
                    graphs[k].node_count(),
                    tp * 1e6 / prof as f64,
                    tm * 1e6 / prof as f64
                );
                continue;
            }
            let t = gcz_traverse::thread_cpu_seconds();
            for _ in 0..prof {
                for k in 1..graphs.len() {
                    let s = graphs[k - 1].position(walks[k - 1].last().expect("walk"));
                    std::hint::black_box(
                        up.update(&graphs[k - 1], &walks[k - 1], &graphs[k], s)
                            .expect("update"),
                    );
                }
            }
            println!(
                "{name}: {:.2} ms per run of updates",
                (gcz_traverse::thread_cpu_seconds() - t) * 1e3 / prof as f64
            );
            continue;
        }
        if cg {
            // for callgrind: the layer loops of the bench (fresh graphs,
            // each layer's start where the last one ended) in functions of
            // their own, so that their inclusive costs are the planning
            let fresh =
                || -> Vec<_> { geoms.iter().map(|g| g.to_graph().expect("graph")).collect() };
            let gm = fresh();
            let t = gcz_traverse::thread_cpu_seconds();
            let a = mh_layers(&gm);
            let tm = gcz_traverse::thread_cpu_seconds() - t;
            let gp = fresh();
            let t = gcz_traverse::thread_cpu_seconds();
            let b = proposed_layers(&gp);
            let tp = gcz_traverse::thread_cpu_seconds() - t;
            println!(
                "{name}: MH {:.2} ms ({a} steps), proposed {:.2} ms ({b} steps)",
                tm * 1e3,
                tp * 1e3
            );
            continue;
        }
        if stats {
            let graphs: Vec<_> = geoms.iter().map(|g| g.to_graph().expect("graph")).collect();
            let mut w = up.plan_first(&graphs[0], None).expect("plan");
            let (mut ch, mut nodes, mut rep, mut untrusted, mut runs, mut comps) =
                (0, 0, 0, 0, 0, 0);
            let mut replanned = 0;
            let (mut two, mut merges, mut added, mut upd, mut chained) = (0, 0, 0, 0, 0);
            for k in 1..graphs.len() {
                let s = graphs[k - 1].position(w.last().expect("walk"));
                let (p, st) = up
                    .update_report(&graphs[k - 1], &w, &graphs[k], s)
                    .expect("update");
                ch += st.changed_nodes;
                nodes += graphs[k].node_count();
                rep += usize::from(st.repaired);
                untrusted += usize::from(!st.trusted);
                runs += st.subpaths;
                comps += graphs[k].component_count();
                replanned += usize::from(st.replanned);
                if !st.replanned {
                    upd += 1;
                    two += st.two_neighbour;
                    merges += st.merges;
                    chained += st.chained;
                    added += st.added_edges;
                }
                w = p.walk;
            }
            let per = |x: usize| x as f64 / upd.max(1) as f64;
            println!(
                "{name:24} spliced layers {upd}: per layer {:.1} two-neighbour splice nodes ({:.1} in chains), {:.1} new edges, {:.1} merges",
                per(two),
                per(chained),
                per(added),
                per(merges)
            );
            println!("{name:24} changed nodes {:.1}% of {nodes}, runs/layer {:.1}, islands/layer {:.2}, repaired {rep}, untrusted {untrusted}, replanned {replanned}", 100.0 * ch as f64 / nodes as f64, runs as f64 / graphs.len() as f64, comps as f64 / graphs.len() as f64);
        }
        let mut best = [f64::INFINITY; 2];
        let mut totals = Vec::new();
        for _ in 0..runs {
            for (i, alg) in ["modified-hierholzer", "proposed"].iter().enumerate() {
                let p = plan_layers(&geoms, alg).expect("plan");
                best[i] = best[i].min(p.plan_time.as_secs_f64());
                if totals.len() < 2 {
                    totals.push(p.totals);
                }
            }
        }
        println!(
            "{name:24} layers {:4} edges {:8}  MH {:7.2} ms  proposed {:7.2} ms  ratio {:.2}  (U-turns {} / {}, travels {} / {}, min {})",
            totals[1].layers,
            totals[1].edges,
            best[0] * 1e3,
            best[1] * 1e3,
            best[1] / best[0],
            totals[0].u_turns,
            totals[1].u_turns,
            totals[0].fast_travels,
            totals[1].fast_travels,
            totals[1].min_fast_travels
        );
    }
}

/// Modified Hierholzer on every layer, as the bench runs it.
#[inline(never)]
fn mh_layers(graphs: &[gcz_traverse::Graph]) -> usize {
    let mh = gcz_traverse::modified_hierholzer::ModifiedHierholzer;
    let mut end = None;
    let mut n = 0;
    for g in graphs {
        let w = mh.plan(g, end).expect("plan");
        end = w.last().and_then(|id| g.position(id));
        n += w.steps.len();
    }
    n
}

/// proposed on every layer (the first planned, the others updated), as
/// the bench runs it.
#[inline(never)]
fn proposed_layers(graphs: &[gcz_traverse::Graph]) -> usize {
    let mut up = ProposedUpdater::new();
    let mut end = None;
    let mut n = 0;
    let mut prev: Option<gcz_traverse::Walk> = None;
    for (k, g) in graphs.iter().enumerate() {
        let w = match &prev {
            Some(pw) => up.update(&graphs[k - 1], pw, g, end),
            None => up.plan_first(g, end),
        }
        .expect("plan");
        end = w.last().and_then(|id| g.position(id));
        n += w.steps.len();
        prev = Some(w);
    }
    n
}
