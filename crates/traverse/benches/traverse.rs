//! Each algorithm on a 21 x 21 grid graph and on a random planar graph of
//! about 400 cells, and the proposed updater on a next layer.
//!
//! Run: `cargo bench -p gcz-traverse --bench traverse`

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use gcz_traverse::ProposedUpdater;
use gcz_traverse::{by_name, generate, LayerUpdater, ALGORITHMS};
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let mut up = ProposedUpdater::new();
    let grid = generate::grid(21);
    let planar = generate::random_planar(23, 7); // 529 squares less ~132 merges
    for (gname, g) in [("grid21", &grid), ("planar400", &planar)] {
        let mut group = c.benchmark_group(format!("plan/{gname}"));
        for name in ALGORITHMS {
            let alg = by_name(name).unwrap();
            group.bench_function(*name, |b| {
                b.iter_batched(
                    || g.clone(), // a fresh graph: no cached cells
                    |g| black_box(alg.plan(&g, None).unwrap()),
                    BatchSize::SmallInput,
                )
            });
        }
        group.finish();
    }
    // the updater: previous layer planned, next layer a fresh graph
    let mut group = c.benchmark_group("update");
    let cases = [
        ("grid21-same", grid.clone(), generate::grid(21)),
        (
            "grid21-corner-merged",
            grid.clone(),
            generate::grid_merged(21, 3),
        ),
        (
            "planar400-other-cells",
            planar.clone(),
            generate::random_planar(23, 8),
        ),
    ];
    for (name, prev, next) in &cases {
        let w = up.plan_report(prev, None).unwrap().walk;
        let start = prev.position(w.last().unwrap());
        let _ = gcz_traverse::metrics(prev, &w);
        // warm the previous layer's cells, as in a layer loop
        let _ = up.update(prev, &w, prev, start).unwrap();
        group.bench_function(format!("proposed/{name}"), |b| {
            b.iter_batched(
                || next.clone(),
                |n| black_box(up.update(prev, &w, &n, start).unwrap()),
                BatchSize::SmallInput,
            )
        });
        group.bench_function(format!("modified-hierholzer/{name}"), |b| {
            let mh = by_name("modified-hierholzer").unwrap();
            b.iter_batched(
                || next.clone(),
                |n| black_box(mh.plan(&n, start).unwrap()),
                BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
