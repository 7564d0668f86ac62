//! Fuzz `gcz plan-graph`'s path: arbitrary bytes as graph JSON, then every
//! algorithm, and the proposed updaters (incremental and cell test) from
//! each walk to the same graph, and once more from the incremental one's
//! own walk (the trusted path). Nothing may panic, and every walk must
//! validate.
#![no_main]

use gcz_traverse::json::parse_graph;
use gcz_traverse::{by_name, validate, LayerUpdater, ProposedCells, ProposedUpdater, ALGORITHMS};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() > 1 << 16 {
        return;
    }
    let Ok(g) = parse_graph(data) else { return };
    let mut up = ProposedUpdater::new();
    for name in ALGORITHMS {
        let w = by_name(name).unwrap().plan(&g, None).unwrap();
        validate(&g, &w).unwrap();
        let w2 = up.update(&g, &w, &g, None).unwrap();
        validate(&g, &w2).unwrap();
        let w3 = up.update(&g, &w2, &g, None).unwrap();
        validate(&g, &w3).unwrap();
        let w4 = ProposedCells.update(&g, &w, &g, None).unwrap();
        validate(&g, &w4).unwrap();
    }
});
