//! Loops one case for profiling: `prof <what> <iterations>` with what in
//! update-grid, converter-grid, improved-naive-grid, mh-grid.
use gcz_traverse::ProposedUpdater;
use gcz_traverse::{by_name, generate, LayerUpdater};

fn sphere(n: usize) {
    let mut up = ProposedUpdater::new();
    let rr: f64 = 10.0;
    let graphs: Vec<gcz_traverse::Graph> = (1..200)
        .filter_map(|k| {
            let z = -rr + k as f64 * 0.1;
            let r = (rr * rr - z * z).max(0.0).sqrt();
            (r >= 1.5).then(|| generate::disc_grid(22, r))
        })
        .collect();
    let mut walks = vec![up.plan_first(&graphs[0], None).unwrap()];
    for k in 1..graphs.len() {
        let s = graphs[k - 1].position(walks[k - 1].last().unwrap());
        let w = up
            .update(&graphs[k - 1], &walks[k - 1], &graphs[k], s)
            .unwrap();
        walks.push(w);
    }
    for _ in 0..n {
        let fresh: Vec<_> = graphs.to_vec();
        for k in 1..graphs.len() {
            let s = graphs[k - 1].position(walks[k - 1].last().unwrap());
            std::hint::black_box(
                up.update(&graphs[k - 1], &walks[k - 1], &fresh[k], s)
                    .unwrap(),
            );
        }
    }
}

fn main() {
    let mut up = ProposedUpdater::new();
    let what = std::env::args().nth(1).unwrap_or_default();
    if what == "planar-other" {
        let g = generate::random_planar(23, 7);
        let nx = generate::random_planar(23, 8);
        let w = up.plan_first(&g, None).unwrap();
        for _ in 0..2000 {
            let n2 = nx.clone();
            std::hint::black_box(up.update(&g, &w, &n2, None).unwrap());
        }
        return;
    }
    if what == "converter-planar" {
        let g = generate::random_planar(23, 7);
        for _ in 0..1000 {
            let g2 = g.clone();
            std::hint::black_box(by_name("converter").unwrap().plan(&g2, None).unwrap());
        }
        return;
    }
    if what == "sphere" {
        sphere(
            std::env::args()
                .nth(2)
                .and_then(|s| s.parse().ok())
                .unwrap_or(20),
        );
        return;
    }
    let n: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000);
    let g = generate::grid(21);
    let w = up.plan_first(&g, None).unwrap();
    let edited = generate::grid_merged(21, 3);
    let s = g.position(w.last().unwrap());
    for _ in 0..n {
        let g2 = g.clone();
        match what.as_str() {
            "none" => {
                std::hint::black_box(&g2);
            }
            "update-grid" => {
                std::hint::black_box(up.update(&g, &w, &g2, s).unwrap());
            }
            "update-edited" => {
                let e2 = edited.clone();
                std::hint::black_box(up.update(&g, &w, &e2, s).unwrap());
            }
            "mh-edited" => {
                let e2 = edited.clone();
                std::hint::black_box(
                    by_name("modified-hierholzer")
                        .unwrap()
                        .plan(&e2, s)
                        .unwrap(),
                );
            }
            "converter-grid" => {
                std::hint::black_box(by_name("converter").unwrap().plan(&g2, None).unwrap());
            }
            "improved-naive-grid" => {
                std::hint::black_box(by_name("improved-naive").unwrap().plan(&g2, None).unwrap());
            }
            _ => {
                std::hint::black_box(
                    by_name("modified-hierholzer")
                        .unwrap()
                        .plan(&g2, None)
                        .unwrap(),
                );
            }
        }
    }
}
