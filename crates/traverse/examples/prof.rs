//! Loops one case for profiling: `prof <what> <iterations>` with what in
//! update-grid, converter-grid, improved-naive-grid, mh-grid.
use gcz_traverse::proposed::Proposed;
use gcz_traverse::{by_name, generate, LayerUpdater, Traversal};

fn main() {
    let what = std::env::args().nth(1).unwrap_or_default();
    let n: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000);
    let g = generate::grid(21);
    let w = Proposed.plan(&g, None).unwrap();
    let edited = generate::grid_merged(21, 3);
    let s = g.position(w.last().unwrap());
    for _ in 0..n {
        let g2 = g.clone();
        match what.as_str() {
            "none" => {
                std::hint::black_box(&g2);
            }
            "update-grid" => {
                std::hint::black_box(Proposed.update(&g, &w, &g2, s).unwrap());
            }
            "update-edited" => {
                let e2 = edited.clone();
                std::hint::black_box(Proposed.update(&g, &w, &e2, s).unwrap());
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
